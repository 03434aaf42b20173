"""Robot profiles as data: body, wheels, and the sonar ring.

Profiles live as YAML files in ``toponav/data/robots``; a user adds one by passing the path of
their own YAML file wherever a profile name is accepted (no code changes).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from toponav.errors import InvalidParameterError, MapFormatError, UnknownNameError
from toponav.yaml_io import safe_load_yaml


@dataclass(frozen=True)
class SonarSpec:
    """A ring of range sensors spaced evenly around the body.

    Parameters
    ----------
    count : int
        Number of sonars; sonar ``k`` looks at ``first_angle_rad + 2 pi k / count`` relative
        to the robot's heading.
    range_m : float
        Maximum range, measured from the body edge.
    aperture_rad : float
        Full opening angle of each cone.
    rays_per_cone : int
        Rays cast across the cone; the nearest echo is returned.
    noise_std_m : float
        Standard deviation of additive Gaussian range noise.
    max_incidence_rad : float or None
        Webots-like rule: a ray hitting a surface at more than this angle of incidence
        returns no echo. ``None`` switches the rule off.
    first_angle_rad : float
        Direction of sonar 0 relative to the heading.
    """

    count: int = 24
    range_m: float = 0.15
    aperture_rad: float = math.radians(15.0)
    rays_per_cone: int = 5
    noise_std_m: float = 0.002
    max_incidence_rad: float | None = math.radians(22.5)
    first_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.count < 1:
            raise InvalidParameterError(f"sonar count must be >= 1, got {self.count}")
        if not self.range_m > 0:
            raise InvalidParameterError(f"sonar range_m must be > 0, got {self.range_m}")
        if not 0 <= self.aperture_rad < math.pi:
            raise InvalidParameterError(
                f"sonar aperture_rad must be in [0, pi), got {self.aperture_rad}"
            )
        if self.rays_per_cone < 1:
            raise InvalidParameterError(
                f"sonar rays_per_cone must be >= 1, got {self.rays_per_cone}"
            )
        if self.noise_std_m < 0:
            raise InvalidParameterError(f"sonar noise_std_m must be >= 0, got {self.noise_std_m}")
        if self.max_incidence_rad is not None and not 0 < self.max_incidence_rad <= math.pi / 2:
            raise InvalidParameterError(
                "sonar max_incidence_rad must be in (0, pi/2] or None, "
                f"got {self.max_incidence_rad}"
            )

    def angles_rad(self) -> NDArray[np.float64]:
        """Mount angle of each sonar relative to the heading, shape ``(count,)``."""
        return self.first_angle_rad + 2.0 * np.pi * np.arange(self.count) / self.count

    def ray_offsets_rad(self) -> NDArray[np.float64]:
        """Angles of the rays within one cone relative to its axis, shape ``(rays_per_cone,)``."""
        if self.rays_per_cone == 1:
            return np.zeros(1)
        half = self.aperture_rad / 2.0
        return np.linspace(-half, half, self.rays_per_cone)


@dataclass(frozen=True)
class RobotSpec:
    """A differential-drive robot with a disc body.

    Parameters
    ----------
    name : str
        Profile name.
    body_radius_m : float
        Radius of the disc body.
    wheel_radius_m : float
        Radius of each wheel.
    axle_length_m : float
        Distance between the wheels.
    max_wheel_speed_radps : float
        Wheel speed limit (both directions).
    sonar : SonarSpec
        The sensor ring, mounted at the body edge.
    """

    name: str
    body_radius_m: float
    wheel_radius_m: float
    axle_length_m: float
    max_wheel_speed_radps: float
    sonar: SonarSpec = SonarSpec()

    def __post_init__(self) -> None:
        for name in ("body_radius_m", "wheel_radius_m", "axle_length_m", "max_wheel_speed_radps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"robot {name} must be > 0, got {value!r}")

    # Cached (in the instance ``__dict__``, not a field: equality, hash and repr are the
    # fields'): the controllers read these limits on every 32 ms step.
    @functools.cached_property
    def max_speed_mps(self) -> float:
        """Top forward speed: both wheels at their limit."""
        return self.wheel_radius_m * self.max_wheel_speed_radps

    @functools.cached_property
    def max_turn_rate_radps(self) -> float:
        """Top turn rate in place: wheels at opposite limits."""
        return 2.0 * self.max_speed_mps / self.axle_length_m


def _profiles_dir() -> Path:
    return Path(str(resources.files("toponav") / "data" / "robots"))


def robot_profile_names() -> list[str]:
    """Names of the built-in robot profiles."""
    return sorted(p.stem for p in _profiles_dir().glob("*.yaml"))


def robot_from_mapping(data: dict, *, source: str) -> RobotSpec:
    """Build a :class:`RobotSpec` from a parsed YAML mapping, naming ``source`` in errors."""
    if not isinstance(data, dict):
        raise MapFormatError(
            f"{source}: a robot profile must be a mapping, got {type(data).__name__}"
        )
    robot_keys = {f.name for f in fields(RobotSpec)} - {"sonar"}
    sonar_keys = {f.name for f in fields(SonarSpec)}
    unknown = set(data) - robot_keys - {"sonar"}
    if unknown:
        raise MapFormatError(f"{source}: unknown robot keys {sorted(unknown)}")
    missing = robot_keys - set(data) - {"name"}
    if missing:
        raise MapFormatError(f"{source}: missing robot keys {sorted(missing)}")
    sonar_data = data.get("sonar", {}) or {}
    if not isinstance(sonar_data, dict):
        raise MapFormatError(f"{source}: 'sonar' must be a mapping")
    unknown = set(sonar_data) - sonar_keys
    if unknown:
        raise MapFormatError(f"{source}: unknown sonar keys {sorted(unknown)}")
    try:
        sonar = SonarSpec(**sonar_data)
        return RobotSpec(
            name=str(data.get("name", Path(source).stem)),
            body_radius_m=data["body_radius_m"],
            wheel_radius_m=data["wheel_radius_m"],
            axle_length_m=data["axle_length_m"],
            max_wheel_speed_radps=data["max_wheel_speed_radps"],
            sonar=sonar,
        )
    except TypeError as exc:
        raise MapFormatError(f"{source}: {exc}") from exc


def load_robot(name_or_path: str | Path) -> RobotSpec:
    """Load a robot profile by built-in name (``khepera``, ``turtlebot``) or YAML path.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in profile name, or the path of a YAML file with the fields of
        :class:`RobotSpec` and a ``sonar`` mapping with the fields of :class:`SonarSpec`.

    Returns
    -------
    RobotSpec
        The profile.

    Examples
    --------
    >>> load_robot("khepera").max_speed_mps
    0.075
    """
    path = Path(name_or_path)
    if path.suffix in {".yaml", ".yml"} or path.exists():
        if not path.is_file():
            raise MapFormatError(f"robot profile file not found: {path}")
        source = str(path)
    else:
        path = _profiles_dir() / f"{name_or_path}.yaml"
        if not path.is_file():
            raise UnknownNameError("robot profile", str(name_or_path), robot_profile_names())
        source = str(name_or_path)
    try:
        data = safe_load_yaml(path.read_text())
    except yaml.YAMLError as exc:
        raise MapFormatError(f"{source}: not valid YAML ({exc})") from exc
    return robot_from_mapping(data, source=source)
