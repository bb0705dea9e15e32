"""Tandem: a robot arm and a human worker sharing an assembly task, co-simulated, with the
robust task planner of Leu et al. (ISFA 2022).

    import tandem
    scene = tandem.Scene.load("scenes/desktop_assembly.toml")
    episode = scene.run(worker="lazy", planner="robust", seed=1)
    episode.completion_s          # seconds
    episode.to_dict()             # what `tandem run --json` prints
    tandem.fit(t, x, y)           # the strokes of one recorded movement (numpy arrays or lists)
    tandem.compare(scene, seeds=100).summary   # what `tandem compare --json` prints
    tandem.tune(scene, [1, 2], episodes=20, worker="lazy").to_dict()  # `tandem tune --json`

Errors in what is asked (a scene, a name, a seed, a file) raise `tandem.TandemError` with the
command line's one-line message.
"""

from ._tandem import (
    TIME_LIMIT_S,
    Comparison,
    Episode,
    Scene,
    Session,
    TandemError,
    Tuning,
    __version__,
    compare,
    fit,
    generate,
    merge,
    tune,
)

__all__ = [
    "Comparison",
    "Episode",
    "Scene",
    "Session",
    "TandemError",
    "TIME_LIMIT_S",
    "Tuning",
    "__version__",
    "compare",
    "fit",
    "generate",
    "merge",
    "tune",
]
