"""``./dev sh CMD`` runs CMD in the caller's directory (relative paths are the user's, nothing lands in the
clone)."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEV = ROOT / "dev"


@pytest.mark.timeout(600)
def test_dev_sh_runs_in_the_callers_directory(tmp_path):
    if not (ROOT / ".venv" / "bin" / "python").exists():
        pytest.skip("no .venv beside ./dev (it is created by ./dev itself)")
    (tmp_path / "in.txt").write_text("mine\n")
    env = {k: v for k, v in os.environ.items() if k != "PWD"}
    py = "import os, pathlib; print(os.getcwd()); print(pathlib.Path('in.txt').read_text().strip()); " \
         "pathlib.Path('out_by_dev_sh.txt').write_text('x')"
    res = subprocess.run([str(DEV), "sh", "python", "-c", py], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    cwd, text = res.stdout.strip().splitlines()[-2:]
    assert Path(cwd).resolve() == tmp_path.resolve()
    assert text == "mine"  # a relative path in the user's command is the user's
    assert (tmp_path / "out_by_dev_sh.txt").exists()
    assert not (ROOT / "out_by_dev_sh.txt").exists()  # nothing written into the clone
