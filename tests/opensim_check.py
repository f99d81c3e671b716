"""OpenSim accepts genu's kinematics: gait2392 driven by `genu kinematics`' `<stem>_ik.mot`;
and `genu forces`' activations and muscle forces load as OpenSim Storage (`check_forces_storage`).

Runs where OpenSim's Python package is installed (``pip install opensim``: the 4.6 wheel
installs from PyPI on Linux x86_64 and CPython 3.11). `.ci/run` runs it in a fresh venv (its
"OpenSim check" step); by hand:

    cargo build --release -p genu-host --bin genu
    python3 -m venv /tmp/osim && /tmp/osim/bin/pip install opensim numpy
    /tmp/osim/bin/python tests/opensim_check.py [TRIAL.c3d]

1. runs ``genu kinematics`` on the trial (default: JW og3 of the data directory) into a
   temporary directory;
2. loads gait2392 (``gait2392/gait2392_thelen2003muscle.osim``) with OpenSim and checks that
   every column of ``<stem>_ik.mot`` names one of its coordinates, and that the header says
   degrees;
3. drives the model through every frame (OpenSim's own reading of the file, coordinates set
   and the model realised to positions: the knee's spline-driven translations included) and
   checks gait2392's knee flexes the way genu's does (``knee_angle_r`` the negative of genu's
   flexion, the deepest flexion in swing);
4. runs OpenSim's InverseDynamicsTool on the motion, which must succeed and write its
   generalised forces (``knee_angle_r_moment``, ...).

Then the peer check of issue 19 on subject01 walk1 (gait2392's example trial), now an
OpenSim-format trial genu runs itself (``--scale-setup``: gait2392 scaled to the static trial,
markers placed, as OpenSim's ScaleTool and MarkerPlacer do):

5. ``genu kinematics`` and ``genu forces --knee spp`` on ``subject01_walk1.trc`` with its
   ``.mot`` ground reactions and ExternalLoads: ``<stem>_ik.mot`` holds gait2392's own
   coordinates of the solved leg, ``<stem>_knee_loads.csv`` genu's knee flexion moment;
6. OpenSim's ScaleTool scales gait2392 with the same set-up (``subject01_Setup_Scale.xml``,
   model scaling only); every column of the ``.mot`` must name one of its coordinates;
7. OpenSim's InverseDynamicsTool runs on genu's ``.mot`` with the trial's ground reactions
   (ExternalLoads), 6 Hz as genu; its ``knee_angle_r_moment`` (internal extension moment) is
   compared with genu's ``kfm_nm`` (external flexion moment: the same sign) over the right
   stance in N·m/kg of the set-up's 72.6 kg: RMS ≤ 0.1 N·m/kg (issue 19's acceptance).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import opensim as osim

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("GENU_DATA") or REPO.parent / "shared" / "data")
GENU = Path(os.environ.get("GENU_BIN") or REPO / "target" / "release" / "genu")


def main() -> int:
    trial = Path(sys.argv[1]) if len(sys.argv) > 1 else DATA / "gc4-jw" / "jw_ngait_og3.c3d"
    model_path = DATA / "gait2392" / "gait2392_thelen2003muscle.osim"
    for p in (trial, model_path, GENU):
        if not p.exists():
            print(f"missing: {p}")
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([str(GENU), "kinematics", str(trial), "--out", tmp], check=True,
                       stdout=subprocess.DEVNULL)
        mot = Path(tmp) / f"{trial.stem}_ik.mot"

        model = osim.Model(str(model_path))
        state = model.initSystem()
        table, labels = columns_are_coordinates(model, mot)
        print(f"{mot.name}: {len(labels)} columns, every one a gait2392 coordinate: {labels}")

        times = np.array(table.getIndependentColumn())
        values = {c: table.getDependentColumn(c).to_numpy() for c in labels}
        solved = np.all(np.isfinite(np.column_stack(list(values.values()))), axis=1)
        knee_r = []
        cs = model.getCoordinateSet()
        for k in np.flatnonzero(solved):
            for c in labels:
                coord = cs.get(c)
                v = values[c][k]
                if coord.getMotionType() == 1:  # rotational: degrees in the file
                    v = np.radians(v)
                coord.setValue(state, float(v), False)
            model.assemble(state)
            model.realizePosition(state)
            knee_r.append(cs.get("knee_angle_r").getValue(state))
        knee_r = np.degrees(knee_r)
        genu_knee = values["knee_angle_r"][solved]
        worst = np.max(np.abs(knee_r - genu_knee))
        print(f"driven through {solved.sum()}/{len(times)} frames; knee_angle_r as OpenSim holds "
              f"it vs the file: worst {worst:.2e}°; deepest {knee_r.min():.1f}°")
        assert worst < 1e-6 and knee_r.min() < -40.0

        # OpenSim's inverse dynamics on the motion (solved frames only, no external loads).
        first, last = times[solved][0], times[solved][-1]
        idt = osim.InverseDynamicsTool()
        idt.setModel(model)
        idt.setCoordinatesFileName(str(mot))
        idt.setLowpassCutoffFrequency(6.0)
        idt.setStartTime(float(first))
        idt.setEndTime(float(last))
        idt.setResultsDir(tmp)
        idt.setOutputGenForceFileName("id.sto")
        excluded = osim.ArrayStr()
        excluded.append("Muscles")
        idt.setExcludedForces(excluded)
        assert idt.run(), "OpenSim's InverseDynamicsTool failed"
        result = osim.TimeSeriesTable(str(Path(tmp) / "id.sto"))
        moment = result.getDependentColumn("knee_angle_r_moment").to_numpy()
        print(f"InverseDynamicsTool: {result.getNumRows()} rows, knee_angle_r_moment "
              f"{moment.min():.1f}..{moment.max():.1f} N·m (generic model, no ground reaction)")
    check_forces_storage(trial, model_path)
    subject01()
    print("opensim_check: OK")
    return 0


def check_forces_storage(trial: Path, model_path: Path) -> None:
    """``genu forces``' muscle files load as OpenSim Storage (what its plotter and tools read):
    ``<stem>_activations.sto`` and ``<stem>_muscle_forces.sto`` open with ``opensim.Storage``,
    in radians-free units (``inDegrees=no``), a row per stance frame, every column after time a
    muscle of gait2392 under its own name, and activation × max isometric force = the force."""
    model = osim.Model(str(model_path))
    muscles = model.getMuscles()
    f_max = {muscles.get(i).getName(): muscles.get(i).getMaxIsometricForce()
             for i in range(muscles.getSize())}
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([str(GENU), "forces", str(trial), "--out", tmp], check=True,
                       stdout=subprocess.DEVNULL)
        loaded = {}
        for kind in ("activations", "muscle_forces"):
            path = Path(tmp) / f"{trial.stem}_{kind}.sto"
            storage = osim.Storage(str(path))
            column_labels = storage.getColumnLabels()
            labels = [column_labels.get(i) for i in range(column_labels.getSize())]
            assert labels[0] == "time", labels[:3]
            unknown = [c for c in labels[1:] if c not in f_max]
            assert not unknown, f"{path.name}: columns that are not gait2392 muscles: {unknown}"
            assert not storage.isInDegrees(), f"{path.name}: inDegrees"
            rows = storage.getSize()
            values = np.array([[storage.getStateVector(r).getData().get(c)
                                for c in range(len(labels) - 1)] for r in range(rows)])
            loaded[kind] = (labels, values)
            print(f"{path.name}: opensim.Storage reads {rows} rows × {len(labels) - 1} muscles")
        labels, a = loaded["activations"]
        _, force = loaded["muscle_forces"]
        expected = a * np.array([f_max[c] for c in labels[1:]])
        worst = np.nanmax(np.abs(expected - force))
        print(f"activation × max isometric force vs force: worst {worst:.2e} N")
        assert worst < 1e-6 * max(1.0, np.nanmax(np.abs(force)))


def columns_are_coordinates(model, mot: Path):
    """The `.mot` as OpenSim reads it and its labels, each of which must name a coordinate of
    `model`, in degrees."""
    coordinates = {model.getCoordinateSet().get(i).getName()
                   for i in range(model.getCoordinateSet().getSize())}
    table = osim.TimeSeriesTable(str(mot))
    labels = list(table.getColumnLabels())
    unknown = [c for c in labels if c not in coordinates]
    assert not unknown, f"columns that are not gait2392 coordinates: {unknown}"
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    return table, labels


def subject01() -> None:
    """Steps 5–7 (module docs)."""
    g = DATA / "gait2392"
    files = {
        "trc": g / "subject01_walk1.trc",
        "grf": g / "subject01_walk1_grf.mot",
        "loads": g / "subject01_walk1_grf.xml",
        "model": g / "gait2392_thelen2003muscle.osim",
        "markers": g / "gait2392_Scale_MarkerSet.xml",
        "setup": g / "subject01_Setup_Scale.xml",
        "static": g / "subject01_static.trc",
    }
    for p in files.values():
        assert p.exists(), f"missing: {p}"
    with tempfile.TemporaryDirectory() as tmp:
        common = [str(files["trc"]), "--grf", str(files["grf"]),
                  "--external-loads", str(files["loads"]), "--osim", str(files["model"]),
                  "--marker-set", str(files["markers"]), "--scale-setup", str(files["setup"]),
                  "--knee", "spp", "--out", tmp]
        subprocess.run([str(GENU), "kinematics", *common], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        subprocess.run([str(GENU), "forces", *common], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        mot = Path(tmp) / "subject01_walk1_ik.mot"

        # OpenSim's own scaling of gait2392 with the set-up genu used.
        scale = osim.ScaleTool(str(files["setup"]))
        maker = scale.getGenericModelMaker()
        maker.setModelFileName(str(files["model"]))
        maker.setMarkerSetFileName(str(files["markers"]))
        scaler = scale.getModelScaler()
        scaler.setMarkerFileName(str(files["static"]))
        scaled_path = Path(tmp) / "subject01_scaled.osim"
        scaler.setOutputModelFileName(str(scaled_path))
        scale.getMarkerPlacer().setApply(False)
        model = scale.createModel()
        assert model is not None, "ScaleTool could not load gait2392"
        model.initSystem()
        assert scaler.processModel(model, "", scale.getSubjectMass()), \
            "ScaleTool's model scaler failed"
        model.printToXML(str(scaled_path))

        model = osim.Model(str(scaled_path))
        model.initSystem()
        table, labels = columns_are_coordinates(model, mot)
        print(f"subject01 {mot.name}: {len(labels)} columns, each a coordinate of the scaled "
              f"gait2392: {labels}")
        times = np.array(table.getIndependentColumn())

        # The ExternalLoads with its data file's absolute path (the tool reads it from there).
        loads_text = files["loads"].read_text()
        loads_text = loads_text.replace("subject01_walk1_grf.mot", str(files["grf"]))
        loads = Path(tmp) / "loads.xml"
        loads.write_text(loads_text)
        idt = osim.InverseDynamicsTool()
        idt.setModel(model)
        idt.setCoordinatesFileName(str(mot))
        idt.setExternalLoadsFileName(str(loads))
        idt.setLowpassCutoffFrequency(6.0)
        idt.setStartTime(float(times[0]))
        idt.setEndTime(float(times[-1]))
        idt.setResultsDir(tmp)
        idt.setOutputGenForceFileName("subject01_id.sto")
        excluded = osim.ArrayStr()
        excluded.append("Muscles")
        idt.setExcludedForces(excluded)
        assert idt.run(), "OpenSim's InverseDynamicsTool failed"
        result = osim.TimeSeriesTable(str(Path(tmp) / "subject01_id.sto"))
        t_id = np.array(result.getIndependentColumn())
        theirs = result.getDependentColumn("knee_angle_r_moment").to_numpy()

        loads_csv = np.genfromtxt(Path(tmp) / "subject01_walk1_knee_loads.csv", delimiter=",",
                                  names=True)
        stance = np.isfinite(loads_csv["stance_pct"])
        mass_kg = 72.6
        opensim_at = np.interp(loads_csv["time_s"], t_id, theirs)
        d = (loads_csv["kfm_nm"] - opensim_at)[stance] / mass_kg
        rms, bias = float(np.sqrt(np.mean(d ** 2))), float(np.mean(d))
        r = float(np.corrcoef(loads_csv["kfm_nm"][stance], opensim_at[stance])[0, 1])
        print(f"subject01 walk1 knee moment, genu vs OpenSim's InverseDynamicsTool on genu's "
              f"kinematics over {stance.sum()} stance frames: RMS {rms:.3f} N·m/kg "
              f"(mean {bias:+.3f}), r {r:.3f}")
        assert rms <= 0.1, f"knee moment RMS {rms:.3f} N·m/kg > 0.1"


if __name__ == "__main__":
    sys.exit(main())
