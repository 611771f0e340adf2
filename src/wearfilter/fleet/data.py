"""Repeated-measures degradation data in ``unit,time,value`` form.

Overview
--------
A degradation data set is a collection of *units* (specimens, lasers, clutches), each with a
path of readings ``value`` at increasing ``time``.  :func:`load_degradation_csv` reads the
tidy CSV layout used by the published data sets (Meeker, Escobar & Pascual, *Statistical
Methods for Reliability Data*, 2nd ed., 2021)::

    unit,time,value
    101,0,0
    101,250,0.4741
    ...

and returns a frozen :class:`DegradationData`.  The loader is strict: a missing column, a
non-numeric or non-finite entry, a repeated or decreasing time within a unit, or an empty or
undecodable file raises :class:`ValueError` naming the file and the line.  It never repairs
data silently.

Choices
    * Unit labels are kept as **strings**, exactly as written in the file (surrounding blanks
      removed), so ``"101"`` and ``"A-7"`` are handled alike; :meth:`DegradationData.unit`
      also accepts the integer ``101``.  Units keep the order of their first appearance.
    * Times must be strictly increasing within a unit, in file order; spacing may be irregular.
      The rows of one unit need not be contiguous.
    * A unit with a single reading is allowed (it still carries a censoring or failure time)
      but flagged: a :class:`DegradationDataWarning` is issued and it is listed in
      :attr:`DegradationData.single_reading_units`.
    * Readings that dip from measurement scatter (e.g. the metal-wear units 104 and 105) are
      kept as measured; :attr:`DegradationData.non_monotone_units` lists such units.  Failure
      is the *first passage* of the threshold, so a later dip below it does not undo a failure.
    * Extra columns are ignored.  Column names are matched after stripping blanks, ignoring
      case.

Failure and censoring
    With a threshold :math:`h`, a unit fails at the time of its first reading with
    ``value >= h``; optionally the time is interpolated linearly between the last reading below
    :math:`h` and that first reading at or above it.  A unit that never reaches :math:`h` is
    right-censored at its last reading: its failure time is only known to be later.

Times and values are in whatever units the file uses (e.g. millions of cycles and inches for
the Alloy-A crack data; hours and percent current increase for the GaAs lasers); the threshold
is in the value unit.

The recommended import is::

    from wearfilter.fleet.data import DegradationData, load_degradation_csv
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from wearfilter.util import check_finite

__all__ = ["DegradationData", "DegradationDataWarning", "load_degradation_csv", "real_data_dir"]

REQUIRED_COLUMNS = ("unit", "time", "value")


class DegradationDataWarning(UserWarning):
    """A data-quality remark that is not an error (e.g. a unit with a single reading)."""


def _label(label: object) -> str:
    if isinstance(label, (bool, np.bool_)):
        raise TypeError(f"unit label {label!r} is invalid: expected a string or an integer")
    if isinstance(label, (float, np.floating)) and float(label).is_integer():
        label = int(label)  # 101.0 -> "101" (pandas may upcast integer labels)
    return str(label).strip()


class DegradationData:
    """Frozen set of degradation paths, one per unit, with an optional failure threshold.

    Parameters
    ----------
    paths : mapping of label -> (times, values)
        For each unit, 1-D arrays of equal length ``>= 1``: ``times`` strictly increasing
        [time unit of the data] and ``values`` [value unit].  Labels are converted to ``str``.
        With covariates, ``(times, values, covariates)`` with ``covariates`` of shape
        ``(n, k)`` (or ``(n,)`` for one): the covariates at each reading (constant or varying
        with time).
    threshold : float, optional
        Failure threshold [value unit]; needed by the failure and censoring methods.
    source : str, optional
        Where the data came from (file path), for messages and ``repr``.
    covariate_names : sequence of str
        Names of the ``k`` covariate columns (e.g. ``("temp_C",)``); empty: none.

    Notes
    -----
    The object is immutable: the arrays are private read-only copies, :attr:`frame` returns a
    new DataFrame each time, and :meth:`with_threshold`, :meth:`subset` and
    :meth:`leave_one_out` return new objects.  Equality compares labels, readings, threshold.
    """

    __slots__ = ("_labels", "_times", "_values", "_index", "_threshold", "_source", "_covs",
                 "_cov_names")

    def __init__(
        self,
        paths: Mapping[object, tuple],
        *,
        threshold: float | None = None,
        source: str | None = None,
        covariate_names: Sequence[str] = (),
    ) -> None:
        src = f"{source}: " if source else ""
        if not isinstance(paths, Mapping) or len(paths) == 0:
            raise ValueError(f"{src}no units: expected at least one unit with readings")
        labels: list[str] = []
        times: list[np.ndarray] = []
        values: list[np.ndarray] = []
        covs: list[np.ndarray] = []
        names = tuple(str(c) for c in covariate_names)
        for raw, path in paths.items():
            lab = _label(raw)
            if not lab:
                raise ValueError(f"{src}unit label {raw!r} is empty: expected a non-empty label")
            if lab in labels:
                raise ValueError(f"{src}unit {lab!r} appears twice: expected distinct labels")
            try:
                t_raw, v_raw, *c_raw = path
            except (TypeError, ValueError):
                raise TypeError(f"{src}unit {lab!r}: expected a (times, values) pair") from None
            if len(c_raw) != (1 if names else 0):
                raise ValueError(
                    f"{src}unit {lab!r} has {len(c_raw)} covariate arrays: expected "
                    f"{'(times, values, covariates)' if names else '(times, values)'}")
            t = np.array(t_raw, dtype=float)
            v = np.array(v_raw, dtype=float)
            if t.ndim != 1 or v.shape != t.shape or t.size == 0:
                raise ValueError(
                    f"{src}unit {lab!r} has times of shape {t.shape} and values of shape "
                    f"{v.shape}: expected two 1-D arrays of the same length >= 1"
                )
            for what, a in (("time", t), ("value", v)):
                bad = np.flatnonzero(~np.isfinite(a))
                if bad.size:
                    raise ValueError(
                        f"{src}unit {lab!r} reading {int(bad[0])} has {what} {a[bad[0]]!r}: "
                        "expected finite numbers"
                    )
            step = np.diff(t)
            if np.any(step <= 0):
                i = int(np.flatnonzero(step <= 0)[0])
                kind = "repeats" if step[i] == 0 else "decreases"
                raise ValueError(
                    f"{src}unit {lab!r}: time {kind} from {t[i]!r} (reading {i}) to "
                    f"{t[i + 1]!r} (reading {i + 1}): expected strictly increasing times"
                )
            if names:
                c = np.array(c_raw[0], dtype=float).reshape(t.size, -1)
                if c.shape[1] != len(names) or not np.all(np.isfinite(c)):
                    raise ValueError(
                        f"{src}unit {lab!r} has covariates of shape {c.shape}: expected "
                        f"({t.size}, {len(names)}) finite numbers for {list(names)}")
                c.setflags(write=False)
                covs.append(c)
            t.setflags(write=False)
            v.setflags(write=False)
            labels.append(lab)
            times.append(t)
            values.append(v)
        thr = None if threshold is None else check_finite("threshold", threshold, "value unit")
        self._set("_labels", tuple(labels))
        self._set("_times", tuple(times))
        self._set("_values", tuple(values))
        self._set("_index", {lab: i for i, lab in enumerate(labels)})
        self._set("_threshold", thr)
        self._set("_source", None if source is None else str(source))
        self._set("_covs", tuple(covs) if names else None)
        self._set("_cov_names", names)

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    def __reduce__(self):
        """Pickle by value (for process pools and Dask): the paths, threshold, source and
        covariate names rebuild an equal object."""
        return (_rebuild, (self._paths(self._labels), self._threshold, self._source,
                           self._cov_names))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"DegradationData is immutable: cannot set {name!r}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"DegradationData is immutable: cannot delete {name!r}")

    # ------------------------------------------------------------------ construction helpers

    @classmethod
    def from_frame(
        cls,
        frame: pd.DataFrame,
        *,
        threshold: float | None = None,
        source: str | None = None,
    ) -> DegradationData:
        """Build from a tidy DataFrame with columns ``unit``, ``time``, ``value``.

        Rows are grouped by unit in order of first appearance; within a unit the row order
        must already have strictly increasing times.
        """
        missing = [c for c in REQUIRED_COLUMNS if c not in frame.columns]
        if missing:
            raise ValueError(
                f"frame is missing column {missing[0]!r}: expected columns "
                f"{list(REQUIRED_COLUMNS)}, found {list(frame.columns)}"
            )
        units = [_label(u) for u in frame["unit"].tolist()]
        t = pd.to_numeric(frame["time"], errors="coerce").to_numpy(dtype=float)
        v = pd.to_numeric(frame["value"], errors="coerce").to_numpy(dtype=float)
        rows: dict[str, list[int]] = {}
        for i, u in enumerate(units):
            rows.setdefault(u, []).append(i)
        paths = {u: (t[idx], v[idx]) for u, idx in rows.items()}
        return cls(paths, threshold=threshold, source=source)

    def with_threshold(self, threshold: float | None) -> DegradationData:
        """The same paths with another failure threshold [value unit]."""
        return DegradationData(self._paths(self._labels), threshold=threshold,
                               source=self._source, covariate_names=self._cov_names)

    def subset(self, labels: Sequence[object]) -> DegradationData:
        """A new data set holding only ``labels`` (in the order given)."""
        labs = [self._key(lab) for lab in labels]
        return DegradationData(self._paths(labs), threshold=self._threshold,
                               source=self._source, covariate_names=self._cov_names)

    def drop_short(self, min_readings: int) -> tuple[DegradationData, list[str]]:
        """The units with at least ``min_readings`` readings, and the labels left out."""
        if isinstance(min_readings, bool) or int(min_readings) != min_readings or \
                min_readings < 1:
            raise ValueError(f"min_readings = {min_readings!r} is invalid: expected an "
                             "integer >= 1")
        short = [u for u, t in zip(self._labels, self._times, strict=True)
                 if t.size < min_readings]
        if not short:
            return self, []
        if len(short) == len(self._labels):
            raise ValueError(f"every unit has fewer than min_readings = {min_readings} "
                             "readings: nothing left to study")
        return self.subset([u for u in self._labels if u not in set(short)]), short

    def leave_one_out(self, label: object) -> tuple[DegradationData, DegradationData]:
        """Split off one unit for validation.

        Parameters
        ----------
        label : str or int
            The held-out unit.

        Returns
        -------
        train : DegradationData
            Every other unit, same threshold.
        test : DegradationData
            The held-out unit alone, same threshold (so ``test.failure_time(label)`` works).

        Raises
        ------
        KeyError
            If ``label`` is not a unit.
        ValueError
            If the data set has a single unit (the training set would be empty).
        """
        lab = self._key(label)
        if len(self._labels) < 2:
            raise ValueError(
                f"leave_one_out({lab!r}) needs at least 2 units: the data set has 1"
            )
        train = [u for u in self._labels if u != lab]
        return self.subset(train), self.subset([lab])

    def _paths(self, labels: Sequence[str]) -> dict[str, tuple]:
        if self._covs is None:
            return {u: (self._times[self._index[u]], self._values[self._index[u]])
                    for u in labels}
        return {u: (self._times[self._index[u]], self._values[self._index[u]],
                    self._covs[self._index[u]]) for u in labels}

    def _key(self, label: object) -> str:
        lab = _label(label)
        if lab not in self._index:
            shown = list(self._labels[:10]) + (["..."] if len(self._labels) > 10 else [])
            raise KeyError(f"unit {label!r} not in the data set: units are {shown}")
        return lab

    # ------------------------------------------------------------------ access

    @property
    def units(self) -> list[str]:
        """Unit labels, in order of first appearance (a new list)."""
        return list(self._labels)

    @property
    def n_units(self) -> int:
        """Number of units."""
        return len(self._labels)

    @property
    def n_readings(self) -> int:
        """Total number of readings over all units."""
        return int(sum(t.size for t in self._times))

    @property
    def threshold(self) -> float | None:
        """Failure threshold [value unit], or None."""
        return self._threshold

    @property
    def covariate_names(self) -> tuple[str, ...]:
        """Names of the covariates (empty tuple: none)."""
        return self._cov_names

    def covariates(self, label: object) -> np.ndarray:
        """Covariates of one unit at each reading, ``(n, k)`` read-only [their units]."""
        if self._covs is None:
            raise ValueError("the data set has no covariates: load it with covariates=[...]")
        return self._covs[self._index[self._key(label)]]

    @property
    def source(self) -> str | None:
        """Where the data came from (file path), or None."""
        return self._source

    def unit(self, label: object) -> tuple[np.ndarray, np.ndarray]:
        """Readings of one unit.

        Parameters
        ----------
        label : str or int
            Unit label (``101`` and ``"101"`` are the same unit).

        Returns
        -------
        times : (n,) ndarray, read-only
            Strictly increasing reading times [time unit].
        values : (n,) ndarray, read-only
            Readings [value unit].
        """
        i = self._index[self._key(label)]
        return self._times[i], self._values[i]

    def __iter__(self) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
        """Iterate over ``(label, times, values)``."""
        return iter(zip(self._labels, self._times, self._values, strict=True))

    def __len__(self) -> int:
        return len(self._labels)

    def __contains__(self, label: object) -> bool:
        try:
            return _label(label) in self._index
        except TypeError:
            return False

    @property
    def frame(self) -> pd.DataFrame:
        """Tidy DataFrame (new each call): columns ``unit`` (str), ``time``, ``value``."""
        counts = [t.size for t in self._times]
        cols = {
            "unit": np.repeat(np.array(self._labels, dtype=object), counts),
            "time": np.concatenate(self._times),
            "value": np.concatenate(self._values),
        }
        if self._covs is not None:
            c = np.concatenate(self._covs)
            cols.update({n: c[:, j] for j, n in enumerate(self._cov_names)})
        return pd.DataFrame(cols)

    @property
    def single_reading_units(self) -> list[str]:
        """Units with only one reading (allowed, but no path shape can be estimated)."""
        return [u for u, t in zip(self._labels, self._times, strict=True) if t.size == 1]

    @property
    def non_monotone_units(self) -> list[str]:
        """Units whose readings decrease somewhere (kept as measured: scatter, not fixed)."""
        return [u for u, v in zip(self._labels, self._values, strict=True)
                if np.any(np.diff(v) < 0)]

    # ------------------------------------------------------------------ failure / censoring

    def _require_threshold(self, what: str) -> float:
        if self._threshold is None:
            raise ValueError(
                f"{what} needs a failure threshold: threshold is None (pass threshold= to "
                "load_degradation_csv or use with_threshold)"
            )
        return self._threshold

    def failure_time(self, label: object, *, interpolate: bool = False) -> float | None:
        """Time at which a unit first reaches the threshold, or None if it never does.

        Parameters
        ----------
        label : str or int
            Unit label.
        interpolate : bool, default False
            False: the time of the first reading with ``value >= threshold`` (what the data
            show; a failure lies between that reading and the one before).  True: the linear
            interpolation between the last reading below the threshold, :math:`(t_0, v_0)`, and
            the first at or above it, :math:`(t_1, v_1)`:

            .. math:: t_f = t_0 + (h - v_0)\\,\\frac{t_1 - t_0}{v_1 - v_0}.

            If the very first reading is already at or above the threshold there is nothing to
            interpolate and its time is returned.

        Returns
        -------
        float or None
            Failure time [time unit]; None for a right-censored unit (see
            :meth:`censoring_time`).
        """
        h = self._require_threshold("failure_time")
        t, v = self.unit(label)
        hit = np.flatnonzero(v >= h)
        if hit.size == 0:
            return None
        i = int(hit[0])
        if not interpolate or i == 0:
            return float(t[i])
        t0, t1, v0, v1 = t[i - 1], t[i], v[i - 1], v[i]  # v0 < h <= v1, so v1 > v0
        return float(t0 + (h - v0) * (t1 - t0) / (v1 - v0))

    def censoring_time(self, label: object) -> float | None:
        """Last reading time of a unit that never reaches the threshold, else None [time unit].

        Such a unit is right-censored: its failure time is only known to exceed this time.
        """
        h = self._require_threshold("censoring_time")
        t, v = self.unit(label)
        return None if np.any(v >= h) else float(t[-1])

    @property
    def failed_units(self) -> list[str]:
        """Units that reach the threshold, in data-set order."""
        h = self._require_threshold("failed_units")
        return [u for u, v in zip(self._labels, self._values, strict=True) if np.any(v >= h)]

    @property
    def censored_units(self) -> list[str]:
        """Units that never reach the threshold (right-censored), in data-set order."""
        failed = set(self.failed_units)
        return [u for u in self._labels if u not in failed]

    # ------------------------------------------------------------------ value semantics

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DegradationData):
            return NotImplemented
        return (
            self._labels == other._labels
            and self._threshold == other._threshold
            and self._cov_names == other._cov_names
            and (self._covs is None or all(np.array_equal(a, b) for a, b in
                                           zip(self._covs, other._covs, strict=True)))
            and all(np.array_equal(a, b) for a, b in zip(self._times, other._times, strict=True))
            and all(np.array_equal(a, b) for a, b in zip(self._values, other._values,
                                                           strict=True))
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: not hashable

    def __repr__(self) -> str:
        src = f", source={self._source!r}" if self._source else ""
        return (f"DegradationData({self.n_units} units, {self.n_readings} readings, "
                f"threshold={self._threshold!r}{src})")


def real_data_dir(data_dir: str | os.PathLike | None = None) -> Path | None:
    """Folder of the published degradation data sets, or None if it is absent.

    Looked for, in order: ``data_dir`` if given; ``$WEARFILTER_REAL_DATA``; the folder
    ``shared/data/real`` beside the project checkout (``<checkout>/../shared/data/real``).
    The files are GPL-3.0 and are read from there, never copied into the project.
    """
    if data_dir is not None:
        cands = [Path(data_dir)]
    else:
        cands = []
        if os.environ.get("WEARFILTER_REAL_DATA"):
            cands.append(Path(os.environ["WEARFILTER_REAL_DATA"]))
        cands.append(Path(__file__).resolve().parents[4] / "shared" / "data" / "real")
        cands.append(Path.cwd().resolve().parent / "shared" / "data" / "real")
    for c in cands:
        if c.is_dir():
            return c
    return None


def _rebuild(paths, threshold, source, names) -> DegradationData:
    return DegradationData(paths, threshold=threshold, source=source, covariate_names=names)


from wearfilter.fleet.csvio import load_degradation_csv  # noqa: E402  (needs DegradationData)
