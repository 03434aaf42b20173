"""Reading YAML text: robot profiles, arena files and ROS map yaml all come through here."""

from __future__ import annotations

from typing import Any

import yaml

# libyaml's parser when PyYAML was built with it (the PyPI wheels are): about ten times
# faster than the pure-Python one on an arena file, which is a few milliseconds of every trial.
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def safe_load_yaml(text: str) -> Any:
    """Parse ``text`` as :func:`yaml.safe_load` does (plain data only, no Python objects).

    Parameters
    ----------
    text : str
        The YAML document.

    Returns
    -------
    Any
        The document's data: dicts, lists, strings, numbers, booleans, ``None``.

    Raises
    ------
    yaml.YAMLError
        When ``text`` is not valid YAML.

    Examples
    --------
    >>> safe_load_yaml("origin: [0, 0, 0]")
    {'origin': [0, 0, 0]}
    """
    return yaml.load(text, Loader=_SAFE_LOADER)
