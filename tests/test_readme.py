"""Every ``linkage ...`` command the README shows runs and exits 0.

The README is the user's manual: its commands are run here from a scratch
folder that sees the repository's example bikes at ``linkage/examples``.
Servers (``linkage view``), installs, notebooks, benchmarks and commands that
rewrite generated code are left out (the viewer has its own tests).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP = ("linkage view", "--regenerate", "pip ", "jupyter ", "pytest", "benchmarks/", "LINKAGE_UPDATE")


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    commands = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = re.sub(r"\s+#\s.*$", "", line).strip()  # drop trailing comments
            if line.startswith(("linkage ", "python ")) and not any(s in line for s in SKIP):
                commands.append(line)
    return commands


COMMANDS = readme_commands()


def test_the_readme_shows_the_commands():
    assert len(COMMANDS) >= 20
    assert any(c.startswith("linkage analyze") for c in COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_runs(command, tmp_path):
    (tmp_path / "linkage").mkdir()
    (tmp_path / "linkage" / "examples").symlink_to(ROOT / "linkage" / "examples")
    bindir = Path(sys.executable).parent
    env = dict(os.environ, MPLBACKEND="Agg", PATH=f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}")
    # "python" in the README means the interpreter running the tests
    shell = re.sub(r"^python ", f"{sys.executable} ", command)
    run = subprocess.run(["bash", "-c", shell], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, f"{command}\n{run.stderr}"
    assert "Traceback" not in run.stderr


def test_example_table_matches_the_analysis():
    """The README's table of example bikes quotes what `linkage analyze` computes."""
    import linkage

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `linkage/examples/(\w+)\.toml` \| [^|]+ \| ([\d.]+) \| ([\d.]+) → ([\d.]+) \((-?\d+) %\) "
                      r"\| (-?\d+) % / (-?\d+) % \((\d+)x(\d+)\) \| ([\d.]+) mm \|(?: [^|]+ \|)*$", text, flags=re.M)
    assert sorted(r[0] for r in rows) == sorted(linkage.examples.names())
    for name, travel, lr0, lr1, prog, squat, rise, ring, cog, growth in rows:
        a = linkage.analyze(linkage.examples.load(name))
        s, z = a.summary, a.at_sag
        assert f"{s['wheel_travel']:.1f}" == travel, name
        assert (f"{s['leverage_ratio_start']:.2f}", f"{s['leverage_ratio_end']:.2f}") == (lr0, lr1), name
        assert f"{s['progression']:.0f}" == prog, name
        assert (f"{z['anti_squat']:.0f}", f"{z['anti_rise']:.0f}") == (squat, rise), name
        assert a.gear == (int(ring), int(cog)), name
        assert f"{z['chain_growth']:.1f}" == growth, name


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    """The README's Python examples run as written (from a folder that sees the examples)."""
    import matplotlib

    matplotlib.use("Agg")
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.S)
    assert blocks
    (tmp_path / "linkage").mkdir()
    (tmp_path / "linkage" / "examples").symlink_to(ROOT / "linkage" / "examples")
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    assert (tmp_path / "horst.json").is_file()
