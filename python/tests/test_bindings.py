"""genu's Python bindings against the ``genu`` command line on the shared data: the same
numbers (every CSV cell as the CLI writes it), the same summaries, the same error messages."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import genu
from conftest import REPO, cli_cell, data, run_genu

OG3 = "gc4-jw/jw_ngait_og3.c3d"
DM = "gc6-dm"


def read_csv(path: Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def assert_table_equals_csv(table, path: Path, text_columns=("frame", "status")):
    header, rows = read_csv(path)
    for name in header:
        assert name in table, f"{name} missing from the binding's table"
    for k, name in enumerate(header):
        column = table[name]
        assert len(column) == len(rows), name
        cells = [r[k] for r in rows]
        if name in text_columns:
            assert list(column) == cells, name
        else:
            ours = [cli_cell(float(x)) for x in column]
            mismatched = [(i, a, b) for i, (a, b) in enumerate(zip(ours, cells)) if a != b]
            assert not mismatched, f"{name}: first mismatches {mismatched[:3]}"


def test_forces_on_og3_equal_the_cli_csv(tmp_path):
    trial = data(OG3)
    data("gait2392/gait2392_thelen2003muscle.osim")
    run_genu(["forces", str(trial), "--out", str(tmp_path)])
    f = genu.forces(trial, knee="lcp")
    assert isinstance(f["medial_n"], np.ndarray) and f["medial_n"].dtype == np.float64
    solved = f["status"] == "solved"
    assert solved.sum() > 0.9 * len(solved)
    # Physical sanity besides equality: compressive compartments, total = medial + lateral.
    assert np.all(f["medial_n"][solved] >= 0) and np.all(f["lateral_n"][solved] >= 0)
    np.testing.assert_allclose(
        f["total_n"][solved], f["medial_n"][solved] + f["lateral_n"][solved], rtol=1e-12
    )
    assert_table_equals_csv(f, tmp_path / "jw_ngait_og3_forces.csv")


def test_contact_on_dm_equals_the_cli_csv(tmp_path):
    d = [data(f"{DM}/{n}") for n in
         ("Femoral_Component_contact.stl", "Tibial_Insert_contact.stl", "Fluoroscopic_Gait_Data.sto")]
    out = tmp_path / "dm-contact.csv"
    run_genu(["contact", "--femur", str(d[0]), "--tibia", str(d[1]), "--poses", str(d[2]),
              "--out", str(out)])
    c = genu.contact(*d)
    assert c["failed"] == []
    assert np.all(c["medial_z_mm"] < 0) and np.all(c["lateral_z_mm"] > 0)
    assert_table_equals_csv(c, out)

    # contact.toml's keys as keyword arguments: the CLI with the same file agrees.
    config = tmp_path / "threshold.toml"
    config.write_text('proximity = "threshold"\nthreshold-m = 0.004\n')
    out2 = tmp_path / "dm-threshold.csv"
    run_genu(["contact", "--femur", str(d[0]), "--tibia", str(d[1]), "--poses", str(d[2]),
              "--out", str(out2), "--config", str(config)])
    c2 = genu.contact(*d, proximity="threshold", threshold_m=0.004)
    assert_table_equals_csv(c2, out2)
    assert not np.array_equal(c2["medial_area_mm2"], c["medial_area_mm2"])

    # genu.fit on the CLI's CSV: the same report as `genu fit --json`.
    cli = json.loads(run_genu(["fit", str(out), "--out", str(tmp_path / "t.toml"), "--json"]).stdout)
    ours = genu.fit(out, out=tmp_path / "t2.toml")
    assert ours["report"] == cli
    assert (tmp_path / "t2.toml").read_text().replace("t2.toml", "") == (
        tmp_path / "t.toml").read_text().replace("t.toml", "")


def test_an_unknown_config_key_raises_with_the_key():
    d = [data(f"{DM}/{n}") for n in
         ("Femoral_Component_contact.stl", "Tibial_Insert_contact.stl", "Fluoroscopic_Gait_Data.sto")]
    with pytest.raises(genu.GenuError, match="max_tilt|max-tilt"):
        genu.contact(*d, max_tilt_deg=10.0)


@pytest.mark.parametrize("job", ["forces", "inspect"])
def test_a_missing_file_raises_with_genus_message(tmp_path, job):
    missing = tmp_path / "no-such-trial.c3d"
    cli = run_genu([job, str(missing)], check=False)
    assert cli.returncode == 3
    expected = cli.stderr.strip().splitlines()[-1].removeprefix("genu: error: ")
    with pytest.raises(genu.GenuError) as raised:
        getattr(genu, job)(missing)
    assert str(raised.value) == expected
    assert str(missing) in str(raised.value)


def test_inspect_has_the_clis_json_keys():
    trial = data(OG3)
    cli = json.loads(run_genu(["inspect", str(trial), "--json"]).stdout)
    assert genu.inspect(trial) == cli


def test_a_wrong_mass_raises_before_any_work():
    with pytest.raises(genu.GenuError, match="plausible"):
        genu.forces(data(OG3), mass_kg=66700.0)


def test_device_config_round_trips(tmp_path):
    fixture = REPO / "fixtures" / "jw-og3-device-config.bin"
    config = genu.read_device_config(fixture)
    assert config == genu.read_device_config(REPO / "fixtures" / "jw-og3-device-config.toml")
    genu.write_device_config(tmp_path / "c.bin", config)
    assert (tmp_path / "c.bin").read_bytes() == fixture.read_bytes()
    genu.write_device_config(tmp_path / "c.toml", config)
    assert genu.read_device_config(tmp_path / "c.toml") == config
    # A broken configuration is refused and nothing is written.
    bad = json.loads(json.dumps(config))
    bad["limits"] = {k: -1.0 for k in bad["limits"]}
    with pytest.raises(genu.GenuError):
        genu.write_device_config(tmp_path / "bad.bin", bad)
    assert not (tmp_path / "bad.bin").exists()
    corrupt = tmp_path / "corrupt.bin"
    raw = bytearray(fixture.read_bytes())
    raw[10] ^= 0xFF
    corrupt.write_bytes(bytes(raw))
    with pytest.raises(genu.GenuError, match="CRC|crc"):
        genu.read_device_config(corrupt)
