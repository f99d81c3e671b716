"""Type stubs of genu's extension module (``genu._genu``, built from ``python/src/lib.rs``).

Users call the wrappers in :mod:`genu`; these are the raw functions under them: tables as
``(names, columns, (text_name, words) | None)``, summaries as JSON text.
"""

from typing import List, Optional, Tuple

_Table = Tuple[List[str], List[List[float]], Optional[Tuple[str, List[str]]]]

class GenuError(Exception):
    """An error of genu's, with the message the ``genu`` command line prints."""

def data_dir() -> str: ...
def inspect(path: str, mass_kg: Optional[float] = None, allow_implausible_mass: bool = False) -> str: ...
def contact(
    femur: str,
    tibia: str,
    poses: str,
    joint_model: Optional[str] = None,
    side_name: str = "right",
    length_unit: str = "auto",
    config_json: Optional[str] = None,
) -> Tuple[_Table, List[Tuple[int, str, str]], List[str]]: ...
def fit(contact_csv: str, out: Optional[str] = None) -> Tuple[str, str]: ...
def forces(
    trial: Optional[str] = None,
    knee: str = "lcp",
    mass_kg: Optional[float] = None,
    allow_implausible_mass: bool = False,
    sex_name: str = "male",
    marker_set: Optional[str] = None,
    trajectory: Optional[str] = None,
    side_name: str = "right",
    osim: Optional[str] = None,
    static_opt: Optional[str] = None,
) -> Tuple[_Table, List[str]]: ...
def validate(
    trial: Optional[str] = None,
    implant_forces: Optional[str] = None,
    knee: str = "lcp",
    mass_kg: Optional[float] = None,
    allow_implausible_mass: bool = False,
    sex_name: str = "male",
    marker_set: Optional[str] = None,
    trajectory: Optional[str] = None,
    side_name: str = "right",
    osim: Optional[str] = None,
    static_opt: Optional[str] = None,
) -> str: ...
def implant(path: str) -> _Table: ...
def read_device_config(path: str) -> str: ...
def write_device_config(path: str, config_json: str) -> None: ...
