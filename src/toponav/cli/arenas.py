"""``toponav arenas``: list the built-in worlds, draw them, or describe one world or map file."""

from __future__ import annotations

import argparse
from pathlib import Path

from toponav.world.core import World


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``arenas`` command."""
    parser = subparsers.add_parser(
        "arenas",
        help="list the built-in arenas (size, cells, free area); draw them with --plot",
        description=(
            "List the paper's five arenas with their size, raster cells and free area. "
            "--plot DIR draws each to DIR/<name>.png; --show loads one arena or map file "
            "and describes it."
        ),
    )
    parser.add_argument("--plot", metavar="DIR", type=Path, help="write one PNG per arena into DIR")
    parser.add_argument(
        "--show",
        metavar="NAME_OR_PATH",
        help="load one arena or map file (ROS yaml/image, HouseExpo json, maze txt) and "
        "describe it",
    )
    parser.add_argument(
        "--resolution",
        metavar="METRES",
        type=float,
        default=None,
        help="cell size for vector worlds (arenas, HouseExpo, mazes); default 0.01",
    )
    parser.set_defaults(handler=run)


def _row(world: World) -> str:
    width, height = world.frame.size_m
    rows, cols = world.frame.shape
    return (
        f"{world.name:<12} {width:.2f} x {height:.2f}  {rows * cols:>8d}  "
        f"{world.free_area_m2:>7.3f}  {world.description}"
    )


def _describe(world: World) -> list[str]:
    width, height = world.frame.size_m
    ox, oy = world.frame.origin_xy_m
    rows, cols = world.frame.shape
    free = int(world.free.sum())
    lines = [
        f"world       {world.name}",
        f"source      {world.metadata.get('source', '-')}",
        f"size        {width:.3f} x {height:.3f} m ({cols} x {rows} cells of "
        f"{world.frame.resolution_m} m)",
        f"origin      ({ox:.3f}, {oy:.3f}) m",
        f"free        {free} cells, {world.free_area_m2:.3f} m^2",
        f"occupied    {rows * cols - free} cells (unknown counts as occupied)",
    ]
    if world.description:
        lines.append(f"description {world.description}")
    if "note" in world.metadata:
        lines.append(f"note        {world.metadata['note']}")
    return lines


def run(args: argparse.Namespace) -> int:
    """List, draw, or describe worlds; returns the exit status."""
    from toponav.world import arena_names, load_arena, load_world  # noqa: PLC0415

    if args.resolution is not None and not args.resolution > 0:
        from toponav.errors import InvalidParameterError  # noqa: PLC0415

        raise InvalidParameterError(f"--resolution must be > 0, got {args.resolution}")
    if args.show is not None:
        world = load_world(args.show, resolution_m=args.resolution)
        print("\n".join(_describe(world)))
        return 0
    resolution = 0.01 if args.resolution is None else args.resolution
    worlds = [load_arena(name, resolution_m=resolution) for name in arena_names()]
    print(f"{'arena':<12} {'size (m)':<11}  {'cells':>8}  {'free m2':>7}  description")
    for world in worlds:
        print(_row(world))
    if args.plot is not None:
        from toponav.plot.world import plot_world  # noqa: PLC0415

        args.plot.mkdir(parents=True, exist_ok=True)
        for world in worlds:
            path = plot_world(world, args.plot / f"{world.name}.png")
            print(f"wrote {path}")
    return 0
