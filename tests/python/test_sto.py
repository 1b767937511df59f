"""musco.read_sto and musco.write_sto: OpenSim storage tables by musco's reader and writer."""

import numpy as np
import pandas as pd
import pytest

import musco
from conftest import DATASETS, ROOT, read_csv


@pytest.fixture(scope="module")
def solution_sto(tmp_path_factory):
    """The .sto and .csv that `Solution.write` (musco solve's writer) gives for elbow_effort."""
    out = tmp_path_factory.mktemp("elbow")
    musco.solve(ROOT / "problems" / "elbow_effort.toml").write(out)
    return out / "elbow_effort_solution.sto", out / "elbow_effort_solution.csv"


def test_read_sto_gives_the_written_numbers(solution_sto):
    sto, csv = solution_sto
    table = musco.read_sto(sto)
    header = table.attrs["header"]
    assert header["inDegrees"] == "no" and header["status"] == "solved"
    assert table.columns[0] == "time"
    solution = read_csv(csv, dtype="float64")
    # 16 significant digits: the .sto keeps the CSV's numbers to 1e-15 relative.
    np.testing.assert_allclose(table["time"], solution["time_s"], rtol=1e-15, atol=0)
    np.testing.assert_allclose(
        table["/forceset/biceps_long"], solution["biceps_long_excitation"], rtol=1e-15, atol=0
    )
    assert len(table.columns) == int(header["num_states"]) + int(header["num_controls"]) + 1


def test_write_sto_round_trips_byte_for_byte(solution_sto, tmp_path):
    sto, _ = solution_sto
    table = musco.read_sto(sto)
    copy = tmp_path / "elbow_effort_solution.sto"
    musco.write_sto(copy, table)
    assert copy.read_bytes() == sto.read_bytes()


def test_write_sto_from_a_dict(tmp_path):
    path = tmp_path / "motion.sto"
    times = np.linspace(0.0, 1.0, 5)
    musco.write_sto(path, {"time": times, "knee_angle_r": np.sin(times)},
                    name="motion", header={"inDegrees": "no"})
    text = path.read_text().splitlines()
    assert text[:6] == ["motion", "inDegrees=no", "DataType=double", "version=3",
                        "OpenSimVersion=4.5", "endheader"]
    assert text[6] == "time\tknee_angle_r"
    back = musco.read_sto(path)
    np.testing.assert_array_equal(back["time"], times)
    np.testing.assert_allclose(back["knee_angle_r"], np.sin(times), rtol=1e-15)


def test_read_sto_reads_opensim_files():
    motions = sorted((DATASETS / "opensim-walking").glob("*.sto")) + sorted(
        (DATASETS / "opensim-walking").glob("*.mot"))
    assert motions
    for path in motions:
        table = musco.read_sto(path)
        assert table.columns[0] == "time" and len(table) > 0
        assert np.all(np.diff(table["time"]) > 0)


def test_bad_tables_raise_value_error_naming_file_and_line(tmp_path):
    path = tmp_path / "bad.sto"
    path.write_text("bad\nversion=1\nendheader\ntime\tq\n0\t1\n0.1\tNaN\n")
    with pytest.raises(ValueError) as caught:
        musco.read_sto(path)
    assert str(caught.value) == (
        f"{path}, line 6: column `q`: NaN is not a finite number; fill or cut the gap"
    )
    with pytest.raises(ValueError, match="no `time` column"):
        musco.write_sto(tmp_path / "x.sto", {"q": [1.0]})
    with pytest.raises(ValueError, match="one per time"):
        musco.write_sto(tmp_path / "x.sto", {"time": [0.0, 1.0], "q": [1.0]})
    with pytest.raises(ValueError, match="No such file"):
        musco.read_sto(tmp_path / "missing.sto")
