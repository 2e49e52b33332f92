"""flatbed from Python: runs, designs and campaigns of the flatness-based FTC testbed as data.

    >>> import flatbed
    >>> r = flatbed.run("assets/scenarios/quadrotor.toml")
    >>> r.summary["isolated"], r.timeseries["t_s"][-1]

Every call releases the GIL while flatbed works. Errors are :class:`FlatbedError` with
flatbed's own message (naming the file, the key and the line of bad input).
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _flatbed
from ._flatbed import Design, FlatbedError, __version__

__all__ = [
    "Campaign",
    "Design",
    "FlatbedError",
    "Run",
    "campaign",
    "design",
    "flatness",
    "isolability",
    "run",
    "systems",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


def _pandas():
    try:
        import pandas
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    return pandas


class Run:
    """One finished run.

    Attributes:
        summary: the run's summary, exactly as ``summary.json`` holds it.
        timeseries: column name → 1-D ``numpy.float64`` array, the columns of
            ``timeseries.csv`` in its order (``t_s`` first, in s; states and inputs in the
            system's units; residuals in theirs, ``<r>_norm`` dimensionless).
        design: the FTC design the run used (reusable with ``run(..., design=...)``).
        out: the output directory, when the run wrote one.
    """

    def __init__(
        self,
        summary: Dict[str, Any],
        timeseries: Dict[str, np.ndarray],
        design: Design,
        out: Optional[Path],
    ) -> None:
        self.summary = summary
        self.timeseries = timeseries
        self.design = design
        self.out = out

    def to_pandas(self):
        """The time series as a ``pandas.DataFrame`` (one column per array)."""
        return _pandas().DataFrame(self.timeseries)

    def __repr__(self) -> str:
        return (
            f"Run(scenario={self.summary.get('header', {}).get('scenario')!r}, "
            f"exit={self.summary.get('exit')!r}, isolated={self.summary.get('isolated')!r}, "
            f"ticks={len(self.timeseries.get('t_s', ()))})"
        )


def _scenario_arg(scenario: Union[PathLike, str]) -> str:
    return os.fspath(scenario)


def run(
    scenario: Union[PathLike, str],
    *,
    out: Optional[PathLike] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    design: Optional[Design] = None,
    pictures: bool = True,
) -> Run:
    """Runs one scenario.

    Args:
        scenario: a scenario file's path, or the scenario's TOML text.
        out: if given, the directory where the files ``flatbed run`` writes go
            (``summary.json``, ``timeseries.csv``, ``design.json``, ``thresholds.json``,
            ``run.mcap`` and, with ``pictures``, ``trajectory.png`` and ``charts/``).
        overrides: values replaced at key paths before validation, e.g.
            ``{"quadrotor.model.mass_kg": 0.55, "faults[0].amplitude": 0.03}``.
        design: an FTC design to reuse (from :func:`design` or ``Run.design``); else it is
            made now (or read from the scenario's ``ftc.thresholds`` file).
        pictures: with ``out``, draw the pictures too.
    """
    summary, series, used = _flatbed.run(
        _scenario_arg(scenario),
        out=None if out is None else os.fspath(out),
        overrides=None if overrides is None else dict(overrides),
        design=design,
        pictures=pictures,
    )
    return Run(summary, series, used, None if out is None else Path(out))


def design(
    scenario: Union[PathLike, str],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    seeds: int = 2,
) -> Design:
    """Makes the FTC design of a scenario on its nominal analytical model.

    Args:
        scenario: a path or TOML text, as for :func:`run`.
        overrides: key-path overrides, as for :func:`run`.
        seeds: noise realisations per calibration variation (1 to 1000).
    """
    return _flatbed.design(
        _scenario_arg(scenario),
        overrides=None if overrides is None else dict(overrides),
        seeds=seeds,
    )


def _column(values: List[str]) -> Union[np.ndarray, List[str]]:
    """A summary.csv column: a bool array if every cell is ``true``/``false``, a float64 array
    if every non-empty cell is a number (empty → NaN), else the strings as a list."""
    if values and all(v in ("true", "false") for v in values):
        return np.array([v == "true" for v in values], dtype=np.bool_)
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=np.float64)
    except ValueError:
        return list(values)


class Campaign:
    """A campaign's output directory.

    Attributes:
        out: the directory.
        report: what the invocation did (runs executed, skipped, failed; throughput).
    """

    def __init__(self, out: Path, report: Dict[str, Any]) -> None:
        self.out = out
        self.report = report

    def _file(self, name: str) -> Path:
        p = self.out / name
        if not p.is_file():
            shard = self.report.get("shard", [0, 1])
            hint = (
                f" (shard {shard[0]}/{shard[1]}: run `flatbed merge` once every shard has "
                "finished)"
                if shard[1] > 1
                else ""
            )
            raise FlatbedError(f"{p}: not written{hint}")
        return p

    @property
    def rows(self) -> Dict[str, Union[np.ndarray, List[str]]]:
        """The rows of ``summary.csv``: column → float64 array (numbers), bool array
        (``true``/``false``) or list of strings."""
        with open(self._file("summary.csv"), newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, [])
            cells: List[List[str]] = [[] for _ in header]
            for row in reader:
                for i, c in enumerate(cells):
                    c.append(row[i] if i < len(row) else "")
        return {name: _column(c) for name, c in zip(header, cells)}

    @property
    def metrics(self) -> List[Dict[str, Any]]:
        """``metrics.json``: one dict per (plant block, fidelity, decision rule), with the
        false-alarm and detection rates, delays and the confusion matrix."""
        with open(self._file("metrics.json"), encoding="utf-8") as f:
            return json.load(f)

    def to_pandas(self):
        """``summary.csv`` as a ``pandas.DataFrame``."""
        return _pandas().read_csv(self._file("summary.csv"))

    def __repr__(self) -> str:
        return f"Campaign(out={str(self.out)!r}, rows={self.report.get('rows')})"


def campaign(
    path: PathLike,
    out: PathLike,
    *,
    jobs: Optional[int] = None,
    shard: Optional[str] = None,
) -> Campaign:
    """Runs a campaign file (resumable: runs already in ``out`` are skipped).

    Args:
        path: the campaign file (TOML).
        out: its output directory.
        jobs: worker threads (default: one per core).
        shard: ``"I/N"`` to run only the indices ≡ I (mod N).
    """
    report = _flatbed.campaign(os.fspath(path), os.fspath(out), jobs=jobs, shard=shard)
    return Campaign(Path(out), report)


def systems() -> List[Dict[str, Any]]:
    """The built-in systems: id, title, states and inputs with units, flat-output sets and
    what they read, residuals and fault hypotheses of the built-in scenario, fidelities,
    mismatch keys, plant targets."""
    return _flatbed.systems()


def flatness(system: str, *, samples: int = 12, max_order: int = 5) -> Dict[str, Any]:
    """The numerical flatness search of a system (as ``flatbed flatness``): one dict per
    candidate (``candidate``, ``flat``, ``order``, ``fraction``, ``singular_samples``,
    ``samples``) and the printed table (``text``)."""
    return _flatbed.flatness(system, samples=samples, max_order=max_order)


def isolability(system: str, *, sets: Optional[List[List[str]]] = None) -> Dict[str, Any]:
    """What combinations of flat-output sets detect and isolate (as ``flatbed
    isolability``): per case the structural signature table and its report (detectable,
    isolable, ambiguity classes), and the MSO analysis. Default: each set, then all."""
    return _flatbed.isolability(system, sets=sets)
