"""Every user error of every subcommand: one line on stderr, exit 2, a traceback only with --debug."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from skewwind_ros.cli.main import main

BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"a{k}: &a{k} [{', '.join(['*a' if k == 1 else f'*a{k - 1}'] * 10)}]\n" for k in range(1, 8))


def _skewwind(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = exc.code
    return rc, capsys.readouterr().err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "typo.yaml").write_text("twin:\n  sample_rate: 20.0\nwind: {U: 30.0}\n")
    (tmp_path / "nobridge.yaml").write_text("twin:\n  bridge: nosuch\nwind: {U: 30.0}\n")
    (tmp_path / "bomb.yaml").write_text(BOMB)
    (tmp_path / "sup.yaml").write_text("nodes:\n  - {name: a, node: anemometer, respwn: true}\n")
    (tmp_path / "corrupt.mcap").write_bytes(b"not an MCAP file\n" * 20)  # skewwind info
    study = "study: {n_modes: 2, flutter: false}\ngrid: {bridge: [section_2dof], U_mps: [20.0]%s}\n"
    (tmp_path / "st_empty.yaml").write_text(study % ", I_u: []")
    (tmp_path / "st_ok.yaml").write_text(study % "")
    (tmp_path / "st_nonlin.yaml").write_text(study % ", aero: [nonlinear]")
    sector = "{direction_deg: 0.0, width_deg: 90.0, probability: 1.0, k: 2.0, A_mps: 10.0}"
    clim = f"climate: {{sectors: [{sector}]}}\n"
    (tmp_path / "st_clim.yaml").write_text(study % ", direction_deg: [200.0]" + clim)
    (tmp_path / "st_other.store").mkdir()
    (tmp_path / "st_other.store" / "study.json").write_text('{"config_hash": "another"}')
    return tmp_path


CASES = [
    # (argv, text the one line must contain); {d} is the fixture folder
    (["run", "--window", "0"], "argument --window: 0: must be >= 1"),
    (["run", "--duration", "-1"], "twin.duration_s = -1.0: must be a finite non-negative number"),
    (["run", "--seed", "-3"], "argument --seed: -3: must be >= 0"),
    (["run", "--timeout-s", "nan"], "argument --timeout-s: 'nan': must be finite"),
    (["run", "--config", "{d}/typo.yaml"], "twin.sample_rate = 20.0: unknown key (did you mean"),
    (["run", "--config", "{d}/nobridge.yaml"], "twin.bridge = 'nosuch': unknown bridge 'nosuch'"),
    (["run", "--config", "{d}/missing.yaml"], "missing.yaml: cannot read twin config"),
    (["run", "--config", "{d}/bomb.yaml"], "bomb.yaml: refused: more than"),
    (["run", "--bogus"], "unrecognized arguments: --bogus"),
    (["run", "--wait-for-node", "9x"], "argument --wait-for-node: not a ROS node name: '9x'"),
    (["flutter", "sweep", "--step-deg", "0"], "argument --step-deg: 0: must be > 0 deg"),
    (["flutter", "sweep", "--step-deg", "400"], "must be <= 360 deg"),
    (["flutter", "section", "--m", "0"], "argument --m: 0: must be > 0"),
    (["flutter", "plate", "--k", "-1"], "argument --k: -1: must be > 0"),
    (["flutter", "bridge", "--theta-deg", "95"], "argument --theta-deg: 95: must be < 90 deg"),
    (["flutter", "bridge", "--n-modes", "0"], "argument --n-modes: 0: must be >= 1"),
    (["flutter", "margin"], "the following arguments are required: --U"),
    (["flutter", "margin", "--U", "30", "--warn", "1.1", "--error", "1.2"], "warn must be > error"),
    (["flutter", "warp"], "invalid choice: 'warp'"),
    (["flutter", "measured", "{d}/missing.json", "--modes", "1"], "missing.json: cannot read"),
    (["flutter", "measured", "{d}/typo.yaml", "--modes", "1"], "neither JSON nor JSON Lines"),
    (["flutter", "measured", "{d}/typo.yaml"], "give the critical mode(s)"),
    (["flutter", "measured", "x", "--level", "1.5"], "argument --level: 1.5"),
    (["flutter", "measured", "x", "--method", "zw_cubic"], "argument --method: invalid choice: 'zw_cubic'"),
    (["validate", "x", "--nperseg", "-4"], "argument --nperseg: -4: must be >= 8"),
    (["validate", "x", "--n-id", "0"], "argument --n-id: 0: must be >= 1"),
    (["validate", "{d}/absent_bag"], "absent_bag"),
    (["validate", "x", "--bridge", "bergsoysund"], "--bridge needs --modes"),
    (["validate", "x", "--bridge", "bergsoysund", "--modes", "{d}/absent.json"], "absent.json"),
    (["wind", "--U", "0"], "wind.U = 0.0: mean wind speed must be > 0 m/s"),
    (["wind", "--sample-rate", "-1"], "argument --sample-rate: -1: must be > 0"),
    (["wind", "--config", "{d}/bomb.yaml"], "bomb.yaml: refused: more than"),
    (["loads", "--samples", "0"], "argument --samples: 0: must be >= 1"),
    (["loads", "--step-deg", "0"], "argument --step-deg: 0: must be > 0 deg"),
    (["modes", "-n", "0"], "argument -n/--n-modes: 0: must be >= 1"),
    (["modes", "nosuch"], "unknown bridge 'nosuch'"),
    (["record", "--chunk-interval-s", "0"], "argument --chunk-interval-s: 0: must be > 0"),
    (["replay", "x", "--rate", "0"], "argument -r/--rate: 0: must be > 0"),
    (["repair"], "the following arguments are required: bag"),
    (["repair", "{d}/absent"], "absent"),
    (["info"], "the following arguments are required: bag"),
    (["record", "-a", "-e", "^/x"], "--all records every topic: give it without topic names or --regex"),
    (["record", "-e", "("], "argument -e/--regex: '(' is not a regular expression"),
    (["replay", "x", "--clock", "0"], "argument --clock: 0: must be > 0"),
    (["replay", "x", "-d", "-1"], "argument -d/--delay: -1: must be >= 0"),
    (["info", "{d}/absent_bag"], "no bag at"),
    (["info", "{d}/corrupt.mcap"], "corrupt.mcap: not a readable MCAP bag (bad_magic"),
    (["sample_bag", "--rate-hz", "0"], "argument --rate-hz: 0: must be > 0"),
    (["import", "x.csv", "--utc-offset-hours", "99"], "argument --utc-offset-hours: 99: must be <= 24 h"),
    (["dashboard", "demo", "--port", "70000"], "argument --port: 70000: must be <= 65535"),
    (["dashboard", "--port", "abc"], "argument --port: invalid int value: 'abc'"),
    (["dashboard", "--port", "70000"], "dashboard.port = 70000: must be <= 65535"),
    (["bench", "nosuch"], "unknown benchmark area(s)"),
    (["chaos", "--minutes", "0"], "argument --minutes: 0: must be > 0"),
    (["chaos", "--config", "{d}/typo.yaml"], "twin.sample_rate = 20.0: unknown key"),
    (["supervise"], "the following arguments are required: launch"),
    (["supervise", "{d}/sup.yaml"], "nodes[0].respwn = True: unknown key (did you mean 'respawn'?)"),
    (["oma", "x", "--max-order", "1"], "argument --max-order: 1: must be >= 2"),
    (["oma", "{d}/absent_bag"], "absent_bag"),
    (["calibrate", "bergsoysund", "{d}/absent_modes.json"], "absent_modes.json"),
    (["calibrate", "bergsoysund", "x.json", "--upper", "0.5"], "argument --upper: 0.5: must be > 1"),
    (["calibrate", "bergsoysund", "{d}/typo.yaml"], "not a modes.json"),
    (["estimate", "{d}/absent_bag"], "absent_bag"),
    (["estimate", "x", "--tau-s", "0"], "argument --tau-s: 0: must be > 0 s"),
    (["estimate", "x", "--bridge", "nosuch"], "unknown bridge 'nosuch'"),
    (["estimate", "x", "--skip-start-s", "-1"], "argument --skip-start-s: -1: must be >= 0 s"),
    (["study", "run", "{d}/st_empty.yaml"], "grid: the study has no cases (an empty axis)"),
    (["study", "run", "{d}/st_clim.yaml"], "direction outside the climate"),
    (["study", "run", "{d}/st_nonlin.yaml"], "the frequency-domain response is linear by definition"),
    (["study", "run", "{d}/st_ok.yaml", "--store", "{d}/ok.store", "--scheduler", "tcp://127.0.0.1:9",
      "--connect-timeout-s", "1"],
     "cannot reach the Dask scheduler tcp://127.0.0.1:9"),
    (["study", "run", "{d}/st_ok.yaml", "--store", "{d}/st_other.store"], "store of another study"),
    (["study", "report", "{d}/st_ok.yaml", "--store", "{d}/absent.store"], "no study store here"),
    (["study", "run", "{d}/st_ok.yaml", "--typo"], "unrecognized arguments: --typo"),
    (["nosuchcommand"], "unknown command 'nosuchcommand'"),
]


@pytest.mark.parametrize("argv, expect", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_user_error_is_one_line_and_exit_2(files, capsys, argv, expect):
    argv = [a.format(d=files) for a in argv]
    rc, err = _skewwind(argv, capsys)
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[")]  # (progress lines)
    if argv[0] != "nosuchcommand":  # (that one prints the command list after its line)
        assert len(lines) == 1, err
    assert expect in lines[0], err
    assert lines[0].startswith(("skewwind", "dashboard")), err  # (`skewwind dashboard` runs the node's main)


def test_every_subcommand_is_in_the_table():
    from skewwind_ros.cli.main import _subcommands

    tried = {c[0][0] for c in CASES}
    assert set(_subcommands()) <= tried, set(_subcommands()) - tried


def _cli(args: list[str], **env) -> subprocess.CompletedProcess:
    e = {**os.environ, **env}
    e.pop("SKEWWIND_DEBUG", None) if not env else None
    return subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", *args], capture_output=True,
                          text=True, timeout=120, env=e)


def test_traceback_only_with_debug(tmp_path):
    cfg = tmp_path / "nobridge.yaml"
    cfg.write_text("twin:\n  bridge: nosuch\nwind: {U: 30.0}\n")
    plain = _cli(["run", "--config", str(cfg)])
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    assert plain.stderr.strip().count("\n") == 0, plain.stderr
    for args, env in ((["--debug", "run", "--config", str(cfg)], {}),
                      (["run", "--config", str(cfg)], {"SKEWWIND_DEBUG": "1"})):
        dbg = _cli(args, **env)
        assert dbg.returncode != 0 and "Traceback" in dbg.stderr and "nosuch" in dbg.stderr


def test_help_into_a_closed_pipe_is_no_traceback(monkeypatch, capsys):
    """``skewwind --help | head -1``: the reader is gone before the text is written."""
    r, w = os.pipe()
    os.close(r)
    out = os.fdopen(w, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", out)
    try:
        assert main(["--help"]) == 141  # 128 + SIGPIPE, quiet (nodes/stdout_pipe.py)
    finally:
        monkeypatch.undo()
        try:
            out.close()
        except BrokenPipeError:
            pass
    assert "Traceback" not in capsys.readouterr().err
