"""The Python package against the command line it shares its library with."""

import json
import os
import pathlib
import subprocess

import pytest

import tandem

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENE = REPO / "scenes" / "desktop_assembly.toml"


def tandem_binary() -> pathlib.Path:
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    path = pathlib.Path(target) / "release" / "tandem"
    if not path.exists():
        pytest.fail(f"{path}: build the command line first (cargo build --release)")
    return path


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(tandem_binary()), *args], capture_output=True, text=True, cwd=REPO
    )


@pytest.fixture(scope="module")
def scene() -> tandem.Scene:
    return tandem.Scene.load(SCENE)


def test_an_episode_is_what_the_command_line_prints(scene):
    episode = scene.run(worker="lazy", seed=1)
    printed = cli("run", str(SCENE), "--worker", "lazy", "--seed", "1", "--json")
    assert printed.returncode == 0, printed.stderr
    assert episode.to_dict() == json.loads(printed.stdout)
    assert episode.completion_s == json.loads(printed.stdout)["completion_s"]
    assert episode.completed


def test_the_same_seed_gives_the_same_episode_and_another_seed_another(scene):
    a = scene.run(worker="slacking", planner="baseline", seed=3, warm_up=0)
    b = scene.run(worker="slacking", planner="baseline", seed=3, warm_up=0)
    c = scene.run(worker="slacking", planner="baseline", seed=4, warm_up=0)
    assert a.to_json() == b.to_json()
    assert a.to_json() != c.to_json()


def test_the_safety_mode_and_planner_are_the_command_lines(scene):
    episode = scene.run(worker="efficient", planner="human", seed=0, safety="ssm")
    printed = cli(
        "run", str(SCENE), "--planner", "human", "--safety", "ssm", "--json"
    )
    assert episode.to_dict() == json.loads(printed.stdout)
    assert episode.to_dict()["safety"]["mode"] == "ssm"
    # Every action the person can do is theirs.
    agents = {a["name"]: a["agent"] for a in episode.to_dict()["actions"]}
    assert set(agents.values()) == {"human"}


@pytest.mark.parametrize(
    "kwargs, args",
    [
        ({"worker": "bogus"}, ["--worker", "bogus"]),
        ({"planner": "nope"}, ["--planner", "nope"]),
        ({"safety": "x"}, ["--safety", "x"]),
        ({"seed": 2**40}, ["--seed", str(2**40)]),
    ],
)
def test_bad_requests_raise_the_command_lines_message(scene, kwargs, args):
    printed = cli("run", str(SCENE), *args)
    assert printed.returncode == 2
    message = printed.stderr.strip().removeprefix("error: ")
    with pytest.raises(tandem.TandemError) as raised:
        scene.run(**kwargs)
    assert str(raised.value) == message


def test_a_scene_that_cannot_be_loaded_says_which(tmp_path):
    missing = tmp_path / "none.toml"
    with pytest.raises(tandem.TandemError, match="none.toml"):
        tandem.Scene.load(missing)
    broken = tmp_path / "broken.toml"
    broken.write_text("[task\n")
    with pytest.raises(tandem.TandemError, match="broken.toml"):
        tandem.Scene.load(broken)


def test_the_files_an_episode_writes_are_written(scene, tmp_path):
    record, trace, percepts = (tmp_path / n for n in ("e.rrd", "e.csv", "e.jsonl"))
    scene.run(seed=2, warm_up=0, record=record, trace=trace, percepts=percepts)
    assert record.stat().st_size > 0
    assert trace.read_text().startswith("t,hand_x,")
    replayed = cli("replay", str(percepts), "--json")
    assert replayed.returncode == 0, replayed.stderr
    decisions = json.loads(replayed.stdout)["decisions"]
    ran = scene.run(seed=2, warm_up=0).to_dict()["decisions"]
    assert decisions == ran


def one_trial(path: pathlib.Path) -> tuple[str, list[float], list[float], list[float], str]:
    """The first trial of a demonstrations file: its name, t, x, y, and its CSV lines."""
    lines = path.read_text().splitlines()
    header, rows = lines[0], [r for r in lines[1:] if r and not r.startswith("#")]
    name = rows[0].split(",")[0]
    mine = [r for r in rows if r.split(",")[0] == name]
    t, x, y = ([float(r.split(",")[i]) for r in mine] for i in (1, 2, 3))
    return name, t, x, y, "\n".join([header, *mine]) + "\n"


def test_fit_is_one_trial_of_the_command_lines_fit(tmp_path):
    name, t, x, y, text = one_trial(REPO / "scenes" / "desktop_demonstrations.csv")
    csv = tmp_path / "trial.csv"
    csv.write_text(text)
    printed = cli("fit", str(csv), "--per-trial", "--json")
    assert printed.returncode == 0, printed.stderr
    (expected,) = json.loads(printed.stdout)["trials"]
    assert tandem.fit(t, x, y, trial=name) == expected
    assert len(expected["strokes"]) >= 2  # a reach and a carry
    numpy = pytest.importorskip("numpy")
    assert tandem.fit(numpy.array(t), numpy.array(x), numpy.array(y), trial=name) == expected


def test_fit_refuses_what_it_cannot_extract():
    t = [0.01 * i for i in range(100)]
    with pytest.raises(tandem.TandemError, match="never change"):
        tandem.fit(t, [0.0] * 100, [0.0] * 100)
    with pytest.raises(tandem.TandemError, match="time does not increase"):
        tandem.fit(t[::-1], t, t)
    with pytest.raises(tandem.TandemError, match="number of strokes"):
        tandem.fit(t, t, t, strokes="many")
    with pytest.raises(TypeError):
        tandem.fit("abc", t, t)


def test_compare_is_the_command_lines_compare(scene, tmp_path):
    csv_path = tmp_path / "rows.csv"
    printed = cli(
        "compare", str(SCENE), "--seeds", "2", "--warm-up", "2", "--json", "--csv", str(csv_path)
    )
    assert printed.returncode == 0, printed.stderr
    comparison = tandem.compare(scene, seeds=2, warm_up=2)
    assert comparison.summary == json.loads(printed.stdout)
    import csv

    with open(csv_path, newline="") as f:
        expected = list(csv.DictReader(f))
    rows = comparison.rows
    assert len(rows) == len(expected) == 5 * 4 * 2
    for mine, theirs in zip(rows, expected):
        assert (mine["worker"], mine["planner"], str(mine["seed"])) == (
            theirs["worker"],
            theirs["planner"],
            theirs["seed"],
        )
        assert mine["completion_s"] == float(theirs["completion_s"])
    with pytest.raises(tandem.TandemError, match="at least 2"):
        tandem.compare(scene, seeds=1)
    pandas = pytest.importorskip("pandas")
    frame = comparison.to_dataframe()
    assert isinstance(frame, pandas.DataFrame) and len(frame) == len(rows)


def test_tune_is_the_command_lines_tune(scene):
    printed = cli(
        "tune", str(SCENE), "--speed-scale", "1,2", "--episodes", "2", "--worker", "lazy",
        "--warm-up", "1", "--json",
    )
    assert printed.returncode == 0, printed.stderr
    tuning = tandem.tune(scene, [1, 2], episodes=2, worker="lazy", warm_up=1)
    assert tuning.to_dict() == json.loads(printed.stdout)
    runs = tuning.to_dict()["runs"]
    assert [r["speed_scale"] for r in runs] == [1.0, 2.0]
    assert all(r["episodes"]["n"] == 2 for r in runs)
    with pytest.raises(tandem.TandemError, match="--speed-scale values must be > 0, got 0"):
        tandem.tune(scene, [1, 0])
    with pytest.raises(tandem.TandemError, match="at least 2"):
        tandem.tune(scene, [1], episodes=1)
    with pytest.raises(tandem.TandemError, match="unknown worker `nobody`"):
        tandem.tune(scene, [1], episodes=2, worker="nobody")
    pandas = pytest.importorskip("pandas")
    frame = tuning.to_dataframe()
    actions = len(runs[0]["actions"])
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 2 * actions
    assert list(frame["speed_scale"]) == [1.0] * actions + [2.0] * actions
    assert list(frame["episodes_mean_s"][:1]) == [runs[0]["episodes"]["mean_s"]]


def test_shards_written_from_python_merge_to_the_whole_sweep(scene, tmp_path):
    whole = tandem.compare(scene, seeds=2, warm_up=1)
    parts = [tmp_path / f"c{i}.csv" for i in range(2)]
    for i, part in enumerate(parts):
        shard = tandem.compare(scene, seeds=2, warm_up=1, shard=f"{i}/2", csv=part)
        assert len(shard.rows) == 20  # its own half of the 40 episodes
    merged = tandem.merge(parts[::-1])
    assert isinstance(merged, tandem.Comparison)
    assert merged.summary == whole.summary and merged.rows == whole.rows
    # The command line merges them to the same report.
    printed = cli("merge", *map(str, parts), "--json")
    assert printed.returncode == 0, printed.stderr
    assert json.loads(printed.stdout) == whole.summary
    # A tune sweep's shards likewise.
    runs = [tmp_path / f"t{i}.csv" for i in range(2)]
    for i, part in enumerate(runs):
        tandem.tune(scene, [1, 2, 0.5], shard=f"{i}/2", csv=part)
    assert tandem.merge(runs).to_dict() == tandem.tune(scene, [1, 2, 0.5]).to_dict()
    # What is not one whole sweep is refused with the command line's message.
    with pytest.raises(tandem.TandemError, match="missing shards: 1/2"):
        tandem.merge(parts[:1])
    with pytest.raises(tandem.TandemError, match="shards of different runs"):
        tandem.merge([parts[0], runs[1]])
    with pytest.raises(tandem.TandemError, match="shard= needs csv="):
        tandem.compare(scene, seeds=2, shard="0/2")
    with pytest.raises(tandem.TandemError, match="I must be below N"):
        tandem.tune(scene, [1], shard="2/2", csv=tmp_path / "x.csv")


def test_generate_writes_the_command_lines_scene(tmp_path):
    scene = tandem.generate(actions=4, robots=1, seed=2, out=tmp_path / "py")
    printed = cli("scene", "generate", "--actions", "4", "--robots", "1", "--seed", "2",
                  "--out", str(tmp_path / "cli"))
    assert printed.returncode == 0, printed.stderr
    assert scene == tmp_path / "py" / "scene.toml"
    for name in ("scene.toml", "demonstrations.csv"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    loaded = tandem.Scene.load(scene)
    assert len(loaded.actions) == 4
    with pytest.raises(tandem.TandemError, match="--actions must be between 1 and"):
        tandem.generate(actions=0, out=tmp_path / "none")


def test_a_session_dropped_before_its_end_ends_its_episodes_thread(scene):
    import gc
    import time

    tasks = pathlib.Path("/proc/self/task")
    if not tasks.exists():
        pytest.skip("counts threads through /proc")
    gc.collect()  # other tests' sessions end first: only these four are counted
    before = len(list(tasks.iterdir()))
    sessions = [scene.session(worker="lazy", seed=s, warm_up=1) for s in range(4)]
    assert all(s.point is not None for s in sessions)
    assert len(list(tasks.iterdir())) >= before + 4, "each episode runs in a thread of its own"
    del sessions
    gc.collect()
    deadline = time.monotonic() + 30
    while len(list(tasks.iterdir())) > before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(list(tasks.iterdir())) <= before, "a dropped session's thread is still running"
    # A session that was answered to the end needs nothing more, and says so.
    session = scene.session(worker="lazy", seed=0, warm_up=1)
    while session.point is not None:
        session.choose(session.point["planned"])
    assert session.episode is not None and session.episode.completed
    with pytest.raises(tandem.TandemError, match="the episode is over"):
        session.choose(None)


@pytest.mark.parametrize("sweep", ["compare", "tune"])
def test_ctrl_c_stops_a_sweep_soon_and_raises_keyboard_interrupt(scene, sweep):
    import _thread
    import threading
    import time

    # Ctrl-C half a second in, as the terminal or a notebook's stop button would send it.
    timer = threading.Timer(0.5, _thread.interrupt_main)
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        if sweep == "compare":
            tandem.compare(scene, seeds=100, warm_up=0)  # about a minute and a half whole
        else:
            tandem.tune(scene, [0.5, 1, 2], episodes=400, warm_up=0)  # about a minute whole
        time.sleep(5)  # the interrupt, had the sweep ended first, would land here
    # It stops after the episodes under way, not at the end of the sweep.
    assert time.monotonic() - started < 20
    timer.cancel()
    # And the scene is fine afterwards.
    assert scene.run(worker="lazy", seed=1, warm_up=0).completed
