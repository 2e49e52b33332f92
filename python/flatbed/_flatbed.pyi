"""Type stubs of the Rust extension ``flatbed._flatbed`` (wrapped by ``flatbed``)."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class FlatbedError(Exception):
    """An error of flatbed; the message names the file, the key and the line it knows."""

class Design:
    """An FTC design (thresholds, signature table, decision rule, calibration report)."""

    @property
    def system(self) -> str: ...
    @property
    def thresholds(self) -> Dict[str, Any]: ...
    @property
    def table(self) -> Dict[str, Any]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def save(self, path: str) -> None: ...
    @staticmethod
    def load(path: str) -> "Design": ...

def systems() -> List[Dict[str, Any]]: ...
def run(
    scenario: str,
    out: Optional[str] = None,
    overrides: Optional[Dict[str, Any]] = None,
    design: Optional[Design] = None,
    pictures: bool = True,
) -> Tuple[Dict[str, Any], Dict[str, npt.NDArray[np.float64]], Design]: ...
def design(
    scenario: str, overrides: Optional[Dict[str, Any]] = None, seeds: int = 2
) -> Design: ...
def campaign(
    path: str, out: str, jobs: Optional[int] = None, shard: Optional[str] = None
) -> Dict[str, Any]: ...
def flatness(system: str, samples: int = 12, max_order: int = 5) -> Dict[str, Any]: ...
def isolability(system: str, sets: Optional[List[List[str]]] = None) -> Dict[str, Any]: ...
