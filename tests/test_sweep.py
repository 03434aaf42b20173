"""The sweep executor: resume, crash isolation, and equal results in-process, pooled and on Dask."""

from __future__ import annotations

import logging
import sys
import warnings
from pathlib import Path

import pytest

from toponav.errors import InvalidParameterError, ToponavError
from toponav.experiment.episode import EpisodeConfig
from toponav.experiment.store import ResultStore, trial_key
from toponav.experiment.sweep import WALL_CLOCK_FIELDS, sweep
from toponav.experiment.trialdata import reproduce_configs

TINY = str(Path(__file__).parent / "data" / "tiny_two_rooms.yaml")


def _configs(trials=2, planners=("frontier", "value-iteration")):
    return reproduce_configs([TINY], planners, trials=trials, seed=3, max_sim_time_s=20.0)


def _comparable(store, keys):
    """Everything a row holds that does not depend on the wall clock."""
    out = {}
    for row in store.rows(keys):
        result = {k: v for k, v in (row.result or {}).items() if k not in WALL_CLOCK_FIELDS}
        out[row.key] = (row.status, result, row.samples, row.artifacts)
    return out


def test_starts_are_shared_by_planners_and_seeded():
    configs = _configs(trials=3, planners=("frontier", "value-iteration", "topological"))
    assert len(configs) == 9
    starts = [{c.start for c in configs if c.seed == s} for s in (3, 4, 5)]
    assert all(len(s) == 1 for s in starts)  # one start per trial, whatever the planner
    assert len({next(iter(s)) for s in starts}) == 3  # different trials, different starts
    assert [c.start for c in configs] == [c.start for c in _configs(3, ("frontier",) * 3)]
    with pytest.raises(InvalidParameterError, match="trials"):
        reproduce_configs([TINY], ["frontier"], trials=0)


@pytest.mark.slow
def test_resume_runs_nothing_twice_and_progress_counts(tmp_path):
    configs = _configs()
    calls = []
    with ResultStore(tmp_path / "r.sqlite") as store:
        first = sweep(configs[:2], store, progress=lambda d, t, o: calls.append((d, t)))
        assert (first.ran, first.skipped, first.errors) == (2, 0, 0)
        assert calls == [(0, 2), (1, 2), (2, 2)]
        second = sweep(configs + configs[:1], store)  # a duplicate runs once
        assert (second.total, second.skipped, second.ran) == (4, 2, 2)
        third = sweep(configs, store)
        assert third.ran == 0
        assert len(store) == 4
        assert set(third.keys) == {trial_key(c) for c in configs}
        for row in store.rows():
            assert row.status == "ok"
            assert row.result["world"] == "tiny-two-rooms"
            assert row.samples["t_s"][0] == 0.0
            assert row.artifacts["map"]["rows"] == 32
            assert len(row.artifacts["trajectory"]) >= 1


@pytest.mark.slow
def test_a_trial_that_raises_is_recorded_and_the_others_finish(tmp_path):
    good = _configs(trials=1)
    bad = EpisodeConfig(
        world=TINY,
        planner="frontier",
        seed=0,
        max_sim_time_s=5.0,
        planner_params=(("no_such_parameter", 1.0),),
    )
    with ResultStore(tmp_path / "r.sqlite") as store:
        summary = sweep([good[0], bad, good[1]], store)
        assert (summary.ran, summary.errors) == (3, 1)
        row = store.get(trial_key(bad))
        assert row.status == "error"
        assert row.result is None
        assert "no_such_parameter" in row.error
        assert "Traceback" in row.error
        assert all(store.get(trial_key(c)).status == "ok" for c in good)
        # Errors count as done unless asked to retry them.
        assert sweep([bad], store).ran == 0
        assert sweep([bad], store, retry_errors=True).ran == 1
    with pytest.raises(InvalidParameterError, match="workers"):
        sweep(good, ResultStore(tmp_path / "x.sqlite"), workers=0)


@pytest.mark.slow
def test_process_pool_matches_in_process(tmp_path):
    bad = EpisodeConfig(
        world=TINY,
        planner="frontier",
        seed=0,
        max_sim_time_s=5.0,
        planner_params=(("no_such_parameter", 1.0),),
    )
    configs = [*_configs(), bad]
    with ResultStore(tmp_path / "a.sqlite") as a, ResultStore(tmp_path / "b.sqlite") as b:
        keys = sweep(configs, a, workers=1).keys
        pooled = sweep(configs, b, workers=2)
        assert (pooled.ran, pooled.errors) == (len(configs), 1)
        assert _comparable(a, keys) == _comparable(b, keys)
        assert "no_such_parameter" in b.get(trial_key(bad)).error


@pytest.mark.slow
def test_dask_local_cluster_matches_local_row_for_row(tmp_path):
    distributed = pytest.importorskip("distributed")
    configs = _configs()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in ("distributed", "tornado", "bokeh"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        cluster = distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=2,
            processes=False,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        )
        try:
            with ResultStore(tmp_path / "a.sqlite") as a, ResultStore(tmp_path / "d.sqlite") as d:
                keys = sweep(configs, a).keys
                on_dask = sweep(configs, d, scheduler=cluster.scheduler_address)
                assert on_dask.ran == len(configs)
                assert _comparable(a, keys) == _comparable(d, keys)
        finally:
            cluster.close()


def test_missing_dask_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with ResultStore(tmp_path / "r.sqlite") as store, pytest.raises(ToponavError, match="dask"):
        sweep(_configs(trials=1), store, scheduler="tcp://127.0.0.1:1")
