"""The README's examples run as printed, and its headline table carries a command per row.

Each ```bash block of README.md is run command by command (a ``cd`` moves the later ones),
with the example paths replaced by ``substitutions`` (the shared KITTI excerpts, a tiny run
made here, folders under ``tmp_path``); every ``odofuse`` command gets its output and cache
folders under ``tmp_path``, and one on the synthetic drive the tiny 40-frame drive of
``.ci/run``. A block listed in ``NOT_RUN`` is not run here, for the reason given there. The
Ray block starts a local head node (``slow``). Every ```python block runs too.
"""

from __future__ import annotations

import os
import re
import shlex
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import skip_or_fail

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
BIN = Path(sys.executable).parent

TINY_SYNTHETIC = [
    "dataset.synthetic.route.n_frames=40", "dataset.synthetic.camera.image_width_px=320",
    "dataset.synthetic.camera.image_height_px=120", "dataset.synthetic.camera.fx_px=250",
    "dataset.synthetic.camera.fy_px=250", "dataset.synthetic.camera.cx_px=159.5",
    "dataset.synthetic.camera.cy_px=59.5", "dataset.synthetic.camera.texture_size_px=512",
]
# first command of a block -> why the test does not run it
NOT_RUN = {
    "python3 -m venv .venv": ".ci/run runs the two first commands in fresh virtual "
                             "environments (and a test cannot run the test suite)",
}
RAY_BLOCK = "ray start --head"
TWO_DRIVES = ("2011_09_26_drive_0005_sync", "2011_09_26_drive_0009_sync")


def bash_blocks() -> list[str]:
    return re.findall(r"```bash\n(.*?)```", README.read_text(), re.S)


def commands(block: str) -> list[list[str]]:
    """The block's commands as argument lists (continuations joined, comments dropped)."""
    out = []
    for line in block.replace("\\\n", " ").splitlines():
        words = shlex.split(line, comments=True)
        if words:
            out.append(words)
    return out


def _not_run(block: str) -> str | None:
    """Why the block is not run here, or None."""
    first = " ".join(commands(block)[0])
    return next((why for start, why in NOT_RUN.items() if first.startswith(start)), None)


def substitutions(kitti: Path | None, run_dir: Path, tmp: Path) -> list[tuple[str, str]]:
    """README example paths -> paths on this machine (longest first)."""
    subs = [("outputs/runs/<date>/<time>", str(run_dir)),
            ("est.txt", str(run_dir / "trajectories" / "vision.kitti.txt")),
            ("poses/00.txt", str(run_dir / "trajectories" / "ground_truth.kitti.txt")),
            ("/shared/odofuse-cache", str(tmp / "cache")),
            ("outputs/runs/evo-example", str(tmp / "evo-example")),
            ("/data/bags", str(tmp / "bags"))]
    if kitti is not None:
        subs.append(("/data/kitti", str(kitti)))
    return subs


def two_drive_root(kitti: Path, tmp: Path) -> Path:
    """A raw root holding two short drives of the shared excerpts (for ``odofuse-drives``)."""
    root = tmp / "raw2" / "2011_09_26"
    root.mkdir(parents=True, exist_ok=True)
    src = kitti / "raw" / "2011_09_26"
    for entry in src.iterdir():
        if entry.is_file() or entry.name in TWO_DRIVES:
            (root / entry.name).symlink_to(entry)
    return root.parent


def prepare(words: list[str], subs: list[tuple[str, str]], tmp: Path, k: int,
            raw2: Path | None) -> list[str]:
    """Substitute paths; give an odofuse command its own folders and the tiny drive."""
    shell = {"&&", "||", ";", "|", ">", "<", "&"} & set(words)
    assert not shell, f"{shlex.join(words)}: shell operators {shell}; list the block in NOT_RUN"
    for old, new in subs:
        words = [w.replace(old, new) for w in words]
    if words[0] == "python":
        words = [sys.executable, *words[1:]]
    odofuse = words[0] in ("odofuse", "odofuse-drives") or words[1:3] == ["-m", "odofuse"]
    if (BIN / words[0]).is_file():  # odofuse, odofuse-drives, odofuse-eval, evo_ape, ray...
        words = [str(BIN / words[0]), *words[1:]]
    if not odofuse:
        return words
    if words[0].endswith("odofuse-drives") and raw2 is not None:
        words = [f"dataset.root={raw2}" if w.startswith("dataset.root=") else w for w in words]
    if not any(w.startswith("hydra.run.dir=") for w in words):
        words.append(f"hydra.run.dir={tmp / f'run{k}'}")
    words += [f"hydra.sweep.dir={tmp / f'sweep{k}'}", "runtime.progress=false"]
    if not any(w.startswith("paths.cache_dir=") for w in words):
        words.append(f"paths.cache_dir={tmp / 'cache'}")
    if not any(w.startswith(("dataset=", "mode=")) for w in words):
        words += TINY_SYNTHETIC
    return words


def run(words: list[str], env: dict[str, str] | None = None, cwd: Path = REPO) -> None:
    res = subprocess.run(words, cwd=cwd, capture_output=True, text=True, timeout=600,
                         env={**os.environ, **(env or {})})
    assert res.returncode == 0, (shlex.join(words), res.stdout[-2000:], res.stderr[-3000:])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run on the tiny synthetic drive (for ``mode=report`` and ``mode=evaluate``)."""
    tmp = tmp_path_factory.mktemp("readme_run")
    run([sys.executable, "-m", "odofuse", "sensors=vision_imu_gps", f"hydra.run.dir={tmp / 'run'}",
         f"paths.cache_dir={tmp / 'cache'}", "runtime.progress=false", *TINY_SYNTHETIC])
    return tmp / "run"


def test_readme_has_bash_blocks_and_the_two_commands_first() -> None:
    blocks = bash_blocks()
    assert len(blocks) >= 3 and _not_run(blocks[0]) == NOT_RUN["python3 -m venv .venv"]
    assert sum(RAY_BLOCK in b for b in blocks) == 1


@pytest.mark.parametrize("index", range(len(bash_blocks())))
def test_readme_bash_block_runs(index: int, tiny_run: Path, tmp_path: Path,
                                request: pytest.FixtureRequest) -> None:
    """Every command of the block exits 0 (in order: a later one may read an earlier one's
    output)."""
    block = bash_blocks()[index]
    if _not_run(block):
        pytest.skip(_not_run(block))
    if RAY_BLOCK in block:
        pytest.skip("the Ray block: test_readme_ray_block_runs")
    kitti = request.getfixturevalue("kitti_root") if "/data/kitti" in block else None
    raw2 = two_drive_root(kitti, tmp_path) if kitti is not None else None
    subs = substitutions(kitti, tiny_run, tmp_path)
    cwd = REPO
    for k, words in enumerate(commands(block)):
        if words[0] == "cd":  # the later commands of the block run there
            cwd = cwd / prepare(words, subs, tmp_path, k, raw2)[1]
            continue
        run(prepare(words, subs, tmp_path, k, raw2), cwd=cwd)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_readme_ray_block_runs(tiny_run: Path, tmp_path: Path) -> None:
    """The Ray block as printed, on a local head node bound to 127.0.0.1 (its own port, its
    own token under a temporary HOME); ``pip install`` is left out (the extra is installed)."""
    if not (BIN / "ray").is_file():
        skip_or_fail('ray is not installed (pip install -e ".[ray]")')
    (block,) = [b for b in bash_blocks() if RAY_BLOCK in b]
    port = _free_port()
    env = {"HOME": str(tmp_path), "RAY_ADDRESS": f"127.0.0.1:{port}"}
    subs = substitutions(None, tiny_run, tmp_path)
    started = False
    try:
        for k, words in enumerate(commands(block)):
            if words[:2] == ["pip", "install"]:
                continue
            if words[:3] == ["ray", "start", "--head"]:
                words = [*words, "--node-ip-address=127.0.0.1", f"--port={port}",
                         "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"]
                started = True
            if words[:2] == ["ray", "stop"]:
                started = False
            run(prepare(words, subs, tmp_path, k, None), env)
    finally:
        if started:
            subprocess.run([str(BIN / "ray"), "stop"], capture_output=True, timeout=120,
                           env={**os.environ, **env})
    summaries = list(tmp_path.glob("sweep*/summary.csv"))
    assert summaries and len(summaries[0].read_text().splitlines()) >= 3


def test_readme_online_example_runs(capsys) -> None:
    """The Online section's Python example runs and its final position error is small."""
    text = README.read_text()
    section = text[text.index("## Online"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md (Online)", "exec"), {})
    err = [float(x) for x in capsys.readouterr().out.strip(" []\n").split()]
    assert len(err) == 3 and max(abs(e) for e in err) < 0.75  # measured: [-0.45 0.6 0.35]


def python_blocks() -> list[tuple[str, list[str]]]:
    """Each ```python block, with the outputs the README says it prints (the backticked
    parts of a paragraph right after it that starts with "prints")."""
    out = []
    for m in re.finditer(r"```python\n(.*?)```\n\n?(.*?)(?:\n\n|$)", README.read_text(), re.S):
        after = m.group(2)
        out.append((m.group(1), re.findall(r"`([^`]+)`", after) if after.startswith("prints")
                    else []))
    return out


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block_runs(index: int, capsys: pytest.CaptureFixture[str]) -> None:
    """Every Python block runs, and prints what the README says it prints."""
    code, printed = python_blocks()[index]
    exec(compile(code, f"README.md (python block {index})", "exec"), {})
    out = capsys.readouterr().out
    for text in printed:
        assert text in out, (text, out)


def test_readme_headline_table_rows_carry_their_command() -> None:
    """The headline table sits between its markers, every row has a figure and the exact
    command of a reference of ``benchmarks/headline.py``."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import headline
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    rows = headline.current_table(README.read_text()).splitlines()
    assert rows[:2] == ["| what | figures | command |", "|---|---|---|"]
    known = {f"`{headline.shown_command(r)}`" for r in headline.REFERENCES}
    assert len(rows) > 2
    for row in rows[2:]:
        what, figures, command = (c.strip() for c in row.strip("|").split(" | "))
        assert what and re.search(r"\d", figures) and command in known, row


def test_readme_worked_example_is_the_headline_scripts_table() -> None:
    """The worked example sits between its markers and is what ``benchmarks/headline.py``
    renders from a metrics document with those figures (``--check`` compares them with a
    run of the synthetic reference)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import headline
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    block = headline.current_table(README.read_text(), headline.EXAMPLE)
    rows = block.splitlines()
    assert rows[0] == "| model | " + " | ".join(headline.EXAMPLE_KEYS) + " |"
    models = {}
    for row in rows[2:]:
        name, *cells = (c.strip() for c in row.strip("|").split(" | "))
        models[name] = dict(zip(headline.EXAMPLE_KEYS, map(float, cells), strict=True))
    assert list(models) == list(headline.EXAMPLE_MODELS)
    assert headline.example_table({"models": models}) == block
    synthetic = next(r for r in headline.REFERENCES if r.name == "synthetic")
    text = README.read_text()
    intro = text[:text.index(headline.EXAMPLE[0])].rsplit("\n\n", 2)[-2]
    assert f"`{headline.shown_command(synthetic)}`" in intro
