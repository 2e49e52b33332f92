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
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _flatbed
from ._flatbed import Design, FlatbedError, __version__

__all__ = [
    "Campaign",
    "Design",
    "FlatMaps",
    "FlatbedError",
    "Run",
    "campaign",
    "design",
    "flat_maps",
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


class FlatMaps:
    """The forward and reverse maps of one flat-output set of a system, in the form
    python-control's ``control.flatsys.FlatSystem`` calls them (see :meth:`to_control`).

    A flag is one row per flat output: ``zflag[i][k]`` is the k-th time derivative of flat
    output i (in its unit per s^k), k = 0 … ``flag_len`` − 1. States and inputs are 1-D arrays
    in the system's order and SI units (``states``, ``inputs``). The model parameters are those
    of the scenario the maps were made from.

    Attributes:
        system: the system's id.
        set: the set's name (e.g. ``"alpha"``).
        outputs: the flat outputs written out (e.g. ``"(x1, x3)"``).
        output_units: their units.
        states: state names; inputs: input names.
        flag_len: entries per row of a flag.
    """

    def __init__(self, inner: "_flatbed.FlatMaps") -> None:
        self._inner = inner
        self.system: str = inner.system
        self.set: str = inner.set
        self.outputs: str = inner.outputs
        self.output_units: List[str] = inner.output_units
        self.states: List[str] = inner.states
        self.inputs: List[str] = inner.inputs
        self.flag_len: int = inner.flag_len

    @staticmethod
    def _no_params(params: Optional[Mapping[str, Any]]) -> None:
        if params:
            raise FlatbedError(
                "flatbed's flat maps take their parameters from the scenario: pass "
                "overrides= to flatbed.flat_maps(...) instead of params"
            )

    def forward(
        self,
        x: Sequence[float],
        u: Sequence[float],
        params: Optional[Mapping[str, Any]] = None,
        *,
        input_derivatives: Optional[Sequence[Sequence[float]]] = None,
    ) -> List[np.ndarray]:
        """The flag at state ``x`` and input ``u``: a list of one 1-D array per flat output.

        ``input_derivatives`` are the rows u̇, ü, … (at most ``flag_len`` − 2); without them
        the input is at rest, as at the end points of a point-to-point plan.
        """
        self._no_params(params)
        du = None
        if input_derivatives is not None and len(input_derivatives) > 0:
            du = np.ascontiguousarray(input_derivatives, dtype=np.float64)
            if du.ndim != 2:
                raise FlatbedError("input_derivatives must be rows u̇, ü, … of the inputs")
        flag = self._inner.forward(
            np.ascontiguousarray(x, dtype=np.float64).ravel(),
            np.ascontiguousarray(u, dtype=np.float64).ravel(),
            du,
        )
        return list(flag)

    def reverse(
        self, zflag: Sequence[Sequence[float]], params: Optional[Mapping[str, Any]] = None
    ) -> Tuple[np.ndarray, np.ndarray]:
        """The state and the input of a flag (one row of ``flag_len`` entries per output)."""
        self._no_params(params)
        try:
            flag = np.ascontiguousarray(zflag, dtype=np.float64)
        except ValueError as e:
            raise FlatbedError(
                f"each row of the flag must have {self.flag_len} entries: {e}"
            ) from e
        if flag.ndim != 2:
            raise FlatbedError(
                f"the flag must be {len(self.inputs)} rows of {self.flag_len} entries"
            )
        return self._inner.reverse(flag)

    def to_control(self, **kwargs: Any):
        """A ``control.flatsys.FlatSystem`` on these maps (needs python-control:
        ``pip install control``), with the system's state and input names and the flat
        outputs as its outputs; ``kwargs`` go to its constructor (e.g. ``name``)."""
        try:
            from control import flatsys
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_control() needs python-control: pip install control") from e
        kwargs.setdefault("name", f"{self.system}-{self.set}")
        return flatsys.FlatSystem(
            self.forward,
            self.reverse,
            inputs=self.inputs,
            outputs=[f"z{i}" for i in range(len(self.inputs))],
            states=self.states,
            **kwargs,
        )

    def __repr__(self) -> str:
        return (
            f"FlatMaps(system={self.system!r}, set={self.set!r}, outputs={self.outputs!r}, "
            f"flag_len={self.flag_len})"
        )


def flat_maps(
    system: str,
    set: Optional[str] = None,
    *,
    scenario: Optional[Union[PathLike, str]] = None,
    overrides: Optional[Mapping[str, Any]] = None,
) -> FlatMaps:
    """The forward and reverse flat maps of one set of a built-in system.

    Args:
        system: the system's id (``"three-tank"``, ``"quadrotor"``, …).
        set: the set's name; default: the system's first set (the one that plans its
            reference).
        scenario: the scenario whose model parameters the maps use (path or TOML text, for
            this system); default: the system's built-in scenario.
        overrides: key-path overrides of the scenario, e.g.
            ``{"quadrotor.model.mass_kg": 0.55}``.
    """
    return FlatMaps(
        _flatbed.flat_maps(
            system,
            set=set,
            scenario=None if scenario is None else _scenario_arg(scenario),
            overrides=None if overrides is None else dict(overrides),
        )
    )
