"""A Gymnasium environment: the agent sits in the planner's seat and chooses what a robot
starts at each decision point (a plan with that robot idle), or that it waits.

    from tandem.gym import AssemblyEnv
    env = AssemblyEnv("scenes/desktop_assembly.toml", worker="lazy")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(info["planned"])

- **Actions**: ``Discrete(n + 1)`` for a task of ``n`` actions: ``i < n`` starts action ``i``
  (``env.actions[i]`` names it) on the robot whose point it is (``info["robot"]``), ``n``
  waits. An action that robot cannot start now (not in ``info["action_mask"]``) is taken as
  waiting, and ``info["invalid"]`` says so.
- **Observations**: what the robots' decision side knows, never the simulation's truth: per
  action, one-hot, whether it is pending and not yet enabled, enabled, being done by the
  person, by a robot, or done; which action the person is believed to be doing, and how many
  seconds the belief predicts remain of it; for each of the scene's ``r`` robots, one-hot,
  whether the point is its own, and how many seconds it expects its action under way to take
  still (0 when idle); the time. That is ``6 n + 2 r + 2`` numbers. The last observation of an
  episode is what the decision side knew when the episode ended (no robot's point).
- **Reward**: minus the simulated seconds since the last decision, so an episode's return is
  minus its completion time.
- **Episodes** end when every action is done (``terminated``), or incomplete (``truncated``):
  at the time limit, when the simulated person is stuck, or on a stop. ``info["t"]`` and
  ``info["completion_s"]`` (at the end) are the simulation's clock, for the reward; the last
  observation's time is when the loop ended, a physics step or so after the last action.
- ``reset(seed=s)`` gives the same episode for the same answers; ``info["planned"]`` is the
  planner's own choice (``planner=``, robust by default): answering it every time gives the
  planner's episode, ``Scene.run(planner=...)``, exactly.

The person is shown the planner's plan; where the agent's choice differs from it, the
actions the plan had given the robot are shown to the person instead. With several robots,
each idle robot's point comes in turn, and the points of one plan share its state (taken
before any of them is answered).
"""

from __future__ import annotations

from typing import Any, Optional, Union

try:
    import gymnasium as gymnasium
    import numpy as np
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError(
        "tandem.gym needs gymnasium and numpy: pip install 'tandem[gym]' (or gymnasium numpy)"
    ) from e

from ._tandem import TIME_LIMIT_S, Scene

# Each action's state, one-hot.
_STATES = ("waiting", "enabled", "human", "robot", "done")


class AssemblyEnv(gymnasium.Env):
    """One scene, one worker; each episode a seed."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scene: Union[str, Scene],
        worker: str = "efficient",
        planner: str = "robust",
        safety: Optional[str] = None,
        warm_up: int = 10,
    ):
        self.scene = scene if isinstance(scene, Scene) else Scene.load(scene)
        self.worker, self.planner, self.safety, self.warm_up = worker, planner, safety, warm_up
        self.actions = self.scene.actions
        n, r = len(self.actions), self.scene.robots
        self.action_space = spaces.Discrete(n + 1)
        size = len(_STATES) * n + n + 1 + 2 * r + 1
        # Flags are 0 or 1; times are seconds within the episode's time limit.
        high = np.full(size, TIME_LIMIT_S, dtype=np.float32)
        high[: len(_STATES) * n + n] = 1.0
        high[self._robot_flags] = 1.0
        self.observation_space = spaces.Box(
            low=np.zeros(size, dtype=np.float32), high=high, dtype=np.float32
        )
        self._session = None
        self._t = 0.0

    # -- the Gymnasium API ----------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31))
        self._session = self.scene.session(
            worker=self.worker,
            planner=self.planner,
            seed=episode_seed,
            safety=self.safety,
            warm_up=self.warm_up,
        )
        self._t = 0.0
        return self._observe(), self._info()

    def step(self, action: Any):
        if self._session is None:
            raise RuntimeError("call reset() before step()")
        point = self._session.point
        if point is None:
            raise RuntimeError("the episode is over: call reset()")
        a = int(action)
        n = len(self.actions)
        invalid = a != n and a not in point["options"]
        self._session.choose(None if (a == n or invalid) else a)
        now = self._now()
        reward = -(now - self._t)
        self._t = now
        episode = self._session.episode
        terminated = episode is not None and episode.completed
        truncated = episode is not None and not episode.completed
        info = self._info()
        info["invalid"] = invalid
        return self._observe(), float(reward), terminated, truncated, info

    # -- what the agent is shown --------------------------------------------------------------

    @property
    def _robot_flags(self) -> slice:
        """Where the one-hot of the robot whose point it is lies in an observation."""
        start = (len(_STATES) + 1) * len(self.actions) + 1
        return slice(start, start + self.scene.robots)

    def _now(self) -> float:
        point = self._session.point
        if point is not None:
            return point["t"]
        return self._session.episode.completion_s

    def _observe(self) -> np.ndarray:
        point = self._session.point
        if point is not None:
            return self._observation(point["state"], point["t"], point["robot"])
        end = self._session.end
        return self._observation(end["state"], end["t"], None)

    def _observation(self, state: dict, t: float, robot: Optional[int]) -> np.ndarray:
        n, r = len(self.actions), self.scene.robots
        obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        for i, (s, enabled) in enumerate(zip(state["actions"], state["enabled"])):
            if s == "pending":
                k = "enabled" if enabled else "waiting"
            elif s.startswith("robot"):
                k = "robot"
            else:
                k = s
            obs[len(_STATES) * i + _STATES.index(k)] = 1.0
        if state["human"] is not None:
            action, remaining = state["human"]
            obs[len(_STATES) * n + action] = 1.0
            obs[(len(_STATES) + 1) * n] = min(remaining, TIME_LIMIT_S)
        flags = self._robot_flags
        if robot is not None:
            obs[flags.start + robot] = 1.0
        for k, job in enumerate(state["robots"]):
            if job is not None:
                obs[flags.stop + k] = min(job[1], TIME_LIMIT_S)
        obs[-1] = min(t, TIME_LIMIT_S)
        return obs

    def _info(self) -> dict:
        n = len(self.actions)
        mask = np.zeros(n + 1, dtype=np.int8)
        mask[n] = 1
        point = self._session.point
        planned, robot = n, None
        if point is not None:
            mask[point["options"]] = 1
            robot = point["robot"]
            if point["planned"] is not None:
                planned = point["planned"]
        info = {"action_mask": mask, "planned": planned, "robot": robot, "t": self._now()}
        episode = self._session.episode
        if episode is not None:
            info["completion_s"] = episode.completion_s
        return info
