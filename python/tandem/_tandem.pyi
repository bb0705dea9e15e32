from os import PathLike
from pathlib import Path
from typing import Any, Optional, Sequence, Union

_Path = Union[str, "PathLike[str]"]

__version__: str
TIME_LIMIT_S: float

class TandemError(Exception):
    """What Tandem cannot use: the message names what and where."""

class Scene:
    """A scene file, loaded (its task, physical scene and human model)."""

    @staticmethod
    def load(path: _Path) -> "Scene": ...
    @property
    def path(self) -> Path: ...
    @property
    def actions(self) -> list[str]: ...
    @property
    def robots(self) -> int: ...
    def session(
        self,
        worker: str = "efficient",
        planner: str = "robust",
        seed: int = 0,
        safety: Optional[str] = None,
        warm_up: int = 10,
    ) -> "Session": ...
    def run(
        self,
        worker: str = "efficient",
        planner: str = "robust",
        seed: int = 0,
        safety: Optional[str] = None,
        warm_up: int = 10,
        record: Optional[_Path] = None,
        trace: Optional[_Path] = None,
        percepts: Optional[_Path] = None,
    ) -> "Episode": ...

class Session:
    """An episode stepped one decision point at a time."""

    @property
    def point(self) -> Optional[dict[str, Any]]: ...
    def choose(self, action: Optional[int], stop: bool = False) -> None: ...
    @property
    def end(self) -> Optional[dict[str, Any]]: ...
    @property
    def episode(self) -> Optional["Episode"]: ...

class Episode:
    """An episode's result."""

    @property
    def completed(self) -> bool: ...
    @property
    def completion_s(self) -> float: ...
    def to_json(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...

def fit(
    t: Sequence[float],
    x: Sequence[float],
    y: Sequence[float],
    strokes: str = "auto",
    trial: str = "0",
) -> dict[str, Any]:
    """The planar strokes of one movement: one trial of `tandem fit --per-trial --json`."""

def compare(
    scene: Scene,
    seeds: int = 100,
    warm_up: int = 10,
    safety: Optional[str] = None,
    shard: Optional[str] = None,
    csv: Optional[_Path] = None,
) -> "Comparison":
    """A compare sweep: every preset worker × planner over the same seeds."""

def merge(files: Sequence[_Path]) -> Union["Comparison", "Tuning"]:
    """Shard files of one compare or tune sweep, put back together."""

class Comparison:
    @property
    def rows(self) -> list[dict[str, Any]]: ...
    @property
    def summary(self) -> dict[str, Any]: ...
    def to_dataframe(self) -> Any: ...

def generate(actions: int, out: _Path, robots: int = 1, seed: int = 0) -> Path:
    """A random assembly line on the desk as a scene folder; the scene file's path."""

def tune(
    scene: Scene,
    speed_scales: Sequence[float],
    episodes: Optional[int] = None,
    worker: str = "efficient",
    planner: str = "robust",
    safety: Optional[str] = None,
    warm_up: int = 10,
    shard: Optional[str] = None,
    csv: Optional[_Path] = None,
) -> "Tuning":
    """The robot's actions (and, with `episodes`, seeded episodes) at each speed scale."""

class Tuning:
    def to_dict(self) -> dict[str, Any]: ...
    def to_dataframe(self) -> Any: ...
