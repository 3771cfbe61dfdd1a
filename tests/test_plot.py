"""`impactdem plot`: a figure from a run file, and a clear error for a file that is not one."""

from click.testing import CliRunner

from impactdem.cli import main


def test_plot_writes_a_png_with_the_fe_outline(tmp_path):
    run = tmp_path / "bar.nc"
    r = CliRunner().invoke(main, ["run", "examples/taylor_bar.toml", "-o", str(run),
                                  "--set", "lattice.elements_across=4", "--set", "time.end=10e-6",
                                  "--set", "output.frames=2"])
    assert r.exit_code == 0, r.output
    png = tmp_path / "bar.png"
    r = CliRunner().invoke(main, ["plot", str(run), "-o", str(png), "--fe", "2"])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_refuses_a_file_that_is_not_a_run(tmp_path):
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    r = CliRunner().invoke(main, ["plot", str(bad)])
    assert r.exit_code == 2
    assert "not an impactdem run file" in r.output and "Traceback" not in r.output
