import re
import subprocess
import sys

import pytest

import basinjax as bj
from basinjax import _cli as cli


def test_run_writes_a_result_and_prints_the_table(tmp_path, capsys):
    out = tmp_path / "r.nc"
    assert cli.main(["run", "--case", "pendulum", "-n", "64", "-o", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "FP" in text and "LC" in text and "64 trials" in text
    res = bj.open_result(out)
    assert res.sizes["trial"] == 64 and int(res["count"].sum()) == 64


def test_bad_n_is_a_clear_error(capsys):
    assert cli.main(["run", "-n", "0", "--no-progress"]) == 2
    assert "`n` must be an int >= 1" in capsys.readouterr().err


def test_help_from_the_console_script():
    proc = subprocess.run(
        [sys.executable, "-m", "basinjax._cli", "--help"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and "basinjax run" in proc.stdout


@pytest.mark.parametrize("case", ["1", "2", "pendulum"])
def test_run_and_plot_at_the_defaults_leave_no_panel_blank(case, tmp_path, capsys):
    """`basinjax run && basinjax plot` as a new user types them (issue 13: at the
    default n every density cell was masked)."""
    res_path = tmp_path / "r.nc"
    assert cli.main(["run", "--case", case, "-o", str(res_path), "--no-progress"]) == 0
    capsys.readouterr()
    assert cli.main(["plot", str(res_path), "-o", str(tmp_path / "figs")]) == 0
    text = capsys.readouterr().out
    panels = re.findall(r"density (\S+): (\d+) cells, (\d+) blank", text)
    assert panels, text
    for pair, cells, blank in panels:
        assert int(blank) <= int(cells) // 10, (pair, cells, blank)
    res = bj.open_result(res_path)
    found = [a for a, c in zip(res.attractor.values, res["count"].values, strict=True) if c > 0]
    files = {p.name for p in (tmp_path / "figs").iterdir()}
    assert "histograms.png" in files
    assert len(files) == 1 + len(found) * len(panels)


def test_basins_command(tmp_path, capsys):
    out = tmp_path / "b.png"
    argv = [
        "basins",
        "--grid",
        "phi=-3.1416:3.1416:6",
        "--grid",
        "phidot=-4:4:5",
        "--fixed",
        "x=-0.18",
        "--fixed",
        "xdot=1.70",
        "-o",
        str(out),
        "--no-progress",
        "--save",
        str(tmp_path / "b.nc"),
    ]
    assert cli.main(argv) == 0
    assert out.stat().st_size > 1000 and "shares: I" in capsys.readouterr().out
    assert cli.main(["basins", "--grid", "phi=1:2"]) == 2
    assert "NAME=LOW:HIGH:POINTS" in capsys.readouterr().err


def test_output_problems_are_found_before_the_run(tmp_path, capsys, monkeypatch):
    """Issue 11.7: a bad output or store path, or a missing extra, is one line and a
    non-zero exit before any trial is integrated (no table, no traceback)."""
    cases = [
        (["-o", "/nonexistent/out.nc"], "directory '/nonexistent' does not exist"),
        (["-o", "/proc/out.nc"], "cannot write '/proc/out.nc'"),  # a read-only place
        (["-o", str(tmp_path / "r.nc"), "--store", "/proc/run.store"], "cannot be created"),
    ]
    for extra, message in cases:
        assert cli.main(["run", "--case", "pendulum", "-n", "64", "--no-progress", *extra]) == 2
        out, err = capsys.readouterr()
        assert message in err and err.startswith("basinjax: error:"), err
        assert "attractor" not in out and "trials/s" not in out  # nothing was run
    monkeypatch.setitem(sys.modules, "zarr", None)  # the zarr extra not installed
    zarr_out = str(tmp_path / "r.zarr")
    argv = ["run", "--case", "pendulum", "-n", "64", "--no-progress", "-o", zarr_out]
    assert cli.main(argv) == 2
    assert 'pip install "basinjax[zarr]"' in capsys.readouterr().err
    assert not (tmp_path / "r.zarr").exists()


def test_plot_of_a_foreign_file_is_a_clear_error(tmp_path, capsys):
    foreign = tmp_path / "other.nc"
    foreign.write_bytes(b"not netcdf")
    assert cli.main(["plot", str(foreign)]) == 2
    assert "is not a basinjax result" in capsys.readouterr().err


def test_run_with_check_prints_the_convergence_report(tmp_path, capsys):
    out = tmp_path / "r.nc"
    argv = ["run", "--case", "pendulum", "-n", "64", "-o", str(out), "--no-progress", "--check"]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "convergence (64 trials re-run): converged" in text
    # The pendulum case runs at dt = 0.1 with max_blocks = 1500: each check doubles one.
    assert "  step (dt=0.05): FP " in text and "  budget (max_blocks=3000): " in text
    assert re.search(r"LC (0\.\d+)->\1", text)  # the same share, trial for trial
