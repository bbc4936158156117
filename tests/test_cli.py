import subprocess
import sys

import basinjax as bj
from basinjax import cli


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
        [sys.executable, "-m", "basinjax.cli", "--help"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and "basinjax run" in proc.stdout
