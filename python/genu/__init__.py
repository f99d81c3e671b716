"""genu: knee contact mechanics, from images to an orthosis controller.

The main jobs of the ``genu`` command line as Python functions. Tables come back as dicts of
numpy arrays keyed by the column names of the CSV the command line writes (same names, same
units, full precision: the CSV rounds to 6 decimals); summaries as dicts with the keys of the
command line's ``--json``. Every error of genu's raises :class:`GenuError` with the message the
command line prints after ``genu: error:``.

Conventions (as everywhere in genu): SI units inside, the unit in every name (``medial_n``,
``flexion_deg``); genu's tibia frame is X anterior, Y proximal, Z to the subject's right (a left
knee is mirrored into a right knee's frame, so medial is always ``z < 0``); knee flexion is
positive in flexion. Data files are found through ``GENU_DATA`` (default: the build tree's
``../shared/data``), see :func:`data_dir`.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _genu
from ._genu import GenuError

__all__ = [
    "GenuError",
    "contact",
    "data_dir",
    "fit",
    "forces",
    "implant",
    "inspect",
    "read_device_config",
    "validate",
    "write_device_config",
]

PathLike = Union[str, "os.PathLike[str]"]


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


def _table(raw: Any) -> Dict[str, np.ndarray]:
    names, columns, text = raw
    out: Dict[str, np.ndarray] = {}
    if text is not None and text[0] == "frame":
        # The contact table's labels come first, as in its CSV.
        out[text[0]] = np.array(text[1], dtype=object)
        text = None
    for name, values in zip(names, columns):
        out[name] = np.asarray(values, dtype=np.float64)
    if text is not None:
        out[text[0]] = np.array(text[1], dtype=object)
    return out


def data_dir() -> str:
    """The data directory genu reads the shared data from (``GENU_DATA``, else the build
    tree's ``../shared/data``)."""
    return os.fspath(_genu.data_dir())


def inspect(
    path: PathLike, mass_kg: Optional[float] = None, allow_implausible_mass: bool = False
) -> Dict[str, Any]:
    """A summary of any file genu reads: C3D, TRC, STO/MOT, OSIM, STL, the implant CSV.

    The keys are ``genu inspect --json``'s (they carry their units: ``point_rate_hz``,
    ``frame_count``, ``duration_s``, ``peak_medial_n``, ...). ``mass_kg`` gives implant forces
    in body weights too.

    Raises:
        GenuError: the file cannot be read, or the mass is implausible.
    """
    return json.loads(_genu.inspect(os.fspath(path), mass_kg, allow_implausible_mass))


def contact(
    femur: PathLike,
    tibia: PathLike,
    poses: PathLike,
    *,
    joint_model: Optional[PathLike] = None,
    side: str = "right",
    length_unit: str = "auto",
    **config: Any,
) -> Dict[str, np.ndarray]:
    """Medial and lateral contact points of posed femur and tibia surfaces, frame by frame.

    As ``genu contact``: ``femur`` and ``tibia`` are STL surfaces in their own frames
    (``length_unit`` ``"m"``, ``"mm"`` or ``"auto"``: metres unless wider than 1 m), ``poses``
    a Grand Challenge fluoroscopy ``.sto``, OpenSim coordinates (with ``joint_model``, an
    ``.osim``) or a genu pose CSV. ``config`` takes contact.toml's keys with ``_`` for ``-``
    (``articular_max_tilt_deg=60.0``, ``max_distance_m=0.010``, ``proximity="relative"``, ...).

    Returns:
        A dict with the CSV's columns: ``frame`` (labels), ``flexion_deg``, and for
        ``medial_``/``lateral_``: ``_x_mm``, ``_y_mm``, ``_z_mm`` (tibia frame),
        ``_femur_x_mm``, ``_femur_y_mm``, ``_femur_z_mm``, ``_min_distance_mm`` (negative in
        penetration), ``_area_mm2``. Frames that fail are left out (as in the CSV) and listed
        with their reason under the key ``failed`` (a list of ``(index, label, why)``).

    Raises:
        GenuError: a file cannot be read, the configuration is wrong, or every frame failed.
    """
    config_json = None
    if config:
        config_json = json.dumps({k.replace("_", "-"): v for k, v in config.items()})
    raw, failed, notes = _genu.contact(
        os.fspath(femur),
        os.fspath(tibia),
        os.fspath(poses),
        _path(joint_model),
        side,
        length_unit,
        config_json,
    )
    out: Dict[str, Any] = _table(raw)
    out["failed"] = failed
    out["notes"] = notes
    return out


def fit(contact_table: PathLike, out: Optional[PathLike] = None) -> Dict[str, Any]:
    """Least-squares cubics of flexion fitted to a contact CSV (``genu fit``).

    Returns:
        ``{"report": ..., "trajectory": ...}``: the residuals and flexion range
        (``genu fit --json``'s keys) and the trajectory file's contents (the coefficients of
        every site and axis, as trajectory.toml has them). ``out``, if given, is the
        trajectory.toml written (all or nothing).

    Raises:
        GenuError: the CSV cannot be read, or has too few postures to fit.
    """
    report, trajectory = _genu.fit(os.fspath(contact_table), _path(out))
    return {"report": json.loads(report), "trajectory": json.loads(trajectory)}


def forces(
    trial: Optional[PathLike] = None,
    *,
    knee: str = "lcp",
    mass_kg: Optional[float] = None,
    allow_implausible_mass: bool = False,
    sex: str = "male",
    marker_set: Optional[PathLike] = None,
    trajectory: Optional[PathLike] = None,
    side: str = "right",
    osim: Optional[PathLike] = None,
    static_opt: Optional[PathLike] = None,
) -> Dict[str, np.ndarray]:
    """Medial and lateral knee contact forces of a gait trial over stance (``genu forces``).

    Multibody kinematic optimisation, inverse dynamics and static optimisation with the knee on
    a contact-point trajectory. The arguments are ``genu forces``' options, with the same
    defaults: ``trial`` a C3D (default: JW's og3 in the data directory); ``knee`` one of
    ``"lcp"``, ``"spp"``, ``"spp-mechanism"``, ``"pcp"`` (with ``trajectory``, a
    trajectory.toml); ``mass_kg`` the body mass (default: the file's PROCESSING:Bodymass, JW's
    66.7 kg for the default trial); ``marker_set`` a built-in name or a markers.toml;
    ``osim`` the muscle model (default: gait2392); ``static_opt`` a static-optimisation TOML.

    Returns:
        A dict with ``<stem>_forces.csv``'s columns, one row per stance frame: ``time_s``,
        ``stance_pct``, ``medial_n``, ``lateral_n``, ``total_n``, ``medial_bw``,
        ``lateral_bw``, ``total_bw``, ``mr`` (medial ratio), ``kam_nm``, ``kfm_nm`` (numpy
        float arrays; NaN forces in failed frames) and ``status`` (``"solved"`` or why the frame
        failed); ``notes``, what the command line says on stderr about the run.

    Raises:
        GenuError: a file cannot be read, the mass is missing or implausible, or no stance
        frame was solved.
    """
    raw, notes = _genu.forces(
        _path(trial),
        knee,
        mass_kg,
        allow_implausible_mass,
        sex,
        _path(marker_set),
        _path(trajectory),
        side,
        _path(osim),
        _path(static_opt),
    )
    out: Dict[str, Any] = _table(raw)
    out["notes"] = notes
    return out


def validate(
    trial: Optional[PathLike] = None,
    implant_forces: Optional[PathLike] = None,
    *,
    knee: str = "lcp",
    mass_kg: Optional[float] = None,
    allow_implausible_mass: bool = False,
    sex: str = "male",
    marker_set: Optional[PathLike] = None,
    trajectory: Optional[PathLike] = None,
    side: str = "right",
    osim: Optional[PathLike] = None,
    static_opt: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """The agreement of one knee model's contact forces with the instrumented implant's
    (``genu validate`` for one ``knee``).

    ``implant_forces`` is the implant CSV of the same trial (default: JW og3's, with the default
    trial); the other arguments are :func:`forces`'.

    Returns:
        ``{"medial": {...}, "lateral": {...}, "total": {...}, "body_mass_kg", "frames",
        "frames_solved"}``, each compartment with ``genu validate --json``'s agreement keys:
        ``rmse_n``, ``rmse_bw``, ``r2``, ``determination``, ``pk1_error_n``, ``pk1_error_pct``,
        ``pk2_error_n``, ``pk2_error_pct``.

    Raises:
        GenuError: as :func:`forces`, or the solved frames do not span the stance.
    """
    return json.loads(
        _genu.validate(
            _path(trial),
            _path(implant_forces),
            knee,
            mass_kg,
            allow_implausible_mass,
            sex,
            _path(marker_set),
            _path(trajectory),
            side,
            _path(osim),
            _path(static_opt),
        )
    )


def implant(path: PathLike) -> Dict[str, np.ndarray]:
    """The instrumented implant's measured forces (a Grand Challenge GC4 CSV): ``time_s``,
    ``medial_n``, ``lateral_n``, ``total_n`` (N, from the four load cells as ``genu inspect``
    reads them) and ``goniometer_deg``.

    Raises:
        GenuError: the file cannot be read or is not an implant CSV.
    """
    return _table(_genu.implant(os.fspath(path)))


def read_device_config(path: PathLike) -> Dict[str, Any]:
    """The device configuration at ``path`` (the binary record the controller reads, or its
    TOML view for ``.toml``), as a dict with the TOML view's keys (``format``, ``trajectory``,
    ``model``, ``limits``, ...). Validated as the device validates it.

    Raises:
        GenuError: the file cannot be read, fails its CRC, or is not a valid configuration.
    """
    return json.loads(_genu.read_device_config(os.fspath(path)))


def write_device_config(path: PathLike, config: Dict[str, Any]) -> None:
    """Writes ``config`` (a dict as :func:`read_device_config` returns) to ``path``: the binary
    record, or the TOML view for ``.toml``. It is validated first; the file is written whole
    or not at all.

    Raises:
        GenuError: the configuration is not valid, or the file cannot be written.
    """
    _genu.write_device_config(os.fspath(path), json.dumps(config))
