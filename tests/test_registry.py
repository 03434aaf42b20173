import pytest

from toponav.errors import InvalidParameterError, UnknownNameError
from toponav.explore.base import Explorer
from toponav.explore.registry import make_explorer, planner_names


@pytest.mark.parametrize("name", planner_names())
def test_every_planner_builds_and_follows_the_protocol(name):
    explorer = make_explorer(name)
    assert isinstance(explorer, Explorer)
    assert explorer.name == name
    assert not explorer.status.done


@pytest.mark.parametrize("name", planner_names())
def test_unknown_keyword_is_bad_input_naming_it(name):
    with pytest.raises(InvalidParameterError, match="no_such_param"):
        make_explorer(name, no_such_param=1)


def test_unknown_planner_suggests_close_name():
    with pytest.raises(UnknownNameError, match="did you mean 'topological'"):
        make_explorer("topologcal")
