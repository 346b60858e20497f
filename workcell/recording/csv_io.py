"""CSV export and import of the ``samples`` channel (docs/recording-format.md, "CSV").

Export writes one row per sample with the header :data:`CSV_HEADER`; floats are written with
``repr`` (the shortest text that reads back to the same float64) and NaN as an empty cell.
Import accepts that two-arm header (any order, any subset holding ``t`` and one arm's x, y, z) or
a single-arm header ``t,x,y,z[,qw,qx,qy,qz][,fx,fy,fz][,grip]``; an empty or "nan" cell is NaN.
The data are not resampled or normalized: learning does that.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from workcell.recording.channels import ARMS, SAMPLES, ChannelSpec, sample_channel
from workcell.recording.exceptions import CsvFormatError, RecordingWriteError
from workcell.recording.format import RecordingMetadata
from workcell.recording.reader import Recording
from workcell.recording.writer import RecordingWriter

# CSV column suffixes -> the samples field they fill, in column order within the field.
CSV_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("tip_pos", ("x", "y", "z")),
    ("tip_quat", ("qw", "qx", "qy", "qz")),
    ("force", ("fx", "fy", "fz")),
    ("grip", ("grip",)),
)
CSV_HEADER: tuple[str, ...] = ("t",) + tuple(
    f"{arm}_{suffix}" for arm in ARMS for _, suffixes in CSV_GROUPS for suffix in suffixes
)
_SINGLE_ARM = tuple(suffix for _, suffixes in CSV_GROUPS for suffix in suffixes)
_ACCEPTED = f"two-arm: {', '.join(CSV_HEADER)}; or single-arm: t, {', '.join(_SINGLE_ARM)}"


def export_csv(recording: Recording, out_path: str | os.PathLike[str]) -> Path:
    """Writes the recording's ``samples`` channel as CSV with the header :data:`CSV_HEADER`.

    Raises:
        UnknownFieldError: the recording has no ``samples`` channel.
        RecordingWriteError: the file cannot be written.
    """
    samples = recording.channel(SAMPLES)
    columns = [0] + [
        samples.spec.slice(f"{arm}/{field}").start + i
        for arm in ARMS
        for field, suffixes in CSV_GROUPS
        for i in range(len(suffixes))
    ]
    table = samples.rows[:, columns]
    out_path = Path(out_path)
    try:
        with open(out_path, "w", encoding="utf-8", newline="") as f:
            f.write(",".join(CSV_HEADER) + "\n")
            for row in table.tolist():
                f.write(",".join("" if math.isnan(v) else repr(v) for v in row) + "\n")
    except OSError as exc:
        raise RecordingWriteError(f"{out_path}: cannot write CSV: {exc}") from exc
    return out_path


def import_csv(
    csv_path: str | os.PathLike[str], *, task: str, arm: str = "left", operator: str = ""
) -> tuple[RecordingMetadata, ChannelSpec, np.ndarray]:
    """Reads a trajectory CSV into a ``samples`` channel; absent fields are NaN.

    Args:
        csv_path: the CSV file.
        task: task name for the metadata.
        arm: "left" or "right": the arm a single-arm CSV is mapped to.
        operator: who performed the demonstration.

    Returns:
        (metadata, spec, rows): ``rows`` is (N, spec.width) float64; ``spec.rate_hz`` and
        ``metadata.rates["record_hz"]`` are 1 / median dt.

    Raises:
        CsvFormatError: unknown, repeated or missing columns, a partial quaternion, position or
            force, a non-numeric cell, a wrong number of cells, or non-increasing ``t``.
    """
    path = Path(csv_path)
    if arm not in ARMS:
        raise CsvFormatError(f"{path}: arm {arm!r} must be one of {', '.join(ARMS)}")
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            lines = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CsvFormatError(f"{path}: cannot read CSV: {exc}") from exc
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise CsvFormatError(f"{path}: empty file, expected a header ({_ACCEPTED})")
    header = [cell.strip().lower() for cell in lines[0]]
    targets = _map_columns(path, header, arm)
    table = _parse_table(path, header, lines[1:])
    spec = sample_channel(rate_hz=_median_rate(table[:, header.index("t")]))
    rows = np.full((len(table), spec.width), np.nan)
    for column, (field, index) in enumerate(targets):
        rows[:, spec.slice(field).start + index] = table[:, column]
    mapped = {field for field, _ in targets}
    present = tuple(name for name in spec.field_names if name in mapped)
    metadata = RecordingMetadata(
        task=task,
        operator=operator,
        rates={"record_hz": spec.rate_hz},
        source=f"csv:{path.name}",
        present_fields={SAMPLES: present},
    )
    return metadata, spec, rows


def import_csv_to_recording(
    csv_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    task: str,
    arm: str = "left",
    operator: str = "",
    overwrite: bool = False,
) -> Path:
    """Imports a CSV (see :func:`import_csv`) and writes ``out_dir/<csv stem>.mcap``.

    Returns:
        The path of the recording written.
    """
    metadata, spec, rows = import_csv(csv_path, task=task, arm=arm, operator=operator)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out_path = out_dir / f"{Path(csv_path).stem}.mcap"
    with RecordingWriter(out_path, metadata, [spec], overwrite=overwrite) as writer:
        writer.append_rows(SAMPLES, rows)
    return out_path


def _map_columns(path: Path, header: Sequence[str], arm: str) -> list[tuple[str, int]]:
    """Returns, per CSV column, the samples field and the index within it that it fills."""
    lookup: dict[str, tuple[str, int]] = {"t": ("t", 0)}
    for field, suffixes in CSV_GROUPS:
        for i, suffix in enumerate(suffixes):
            for side in ARMS:
                lookup[f"{side}_{suffix}"] = (f"{side}/{field}", i)
    single = [name for name in header if name in _SINGLE_ARM]
    double = [name for name in header if name in lookup and name != "t"]
    if single and double:
        raise CsvFormatError(
            f"{path}: header mixes single-arm columns ({', '.join(single)}) with two-arm "
            f"columns ({', '.join(double)}); use one form"
        )
    if single:
        for field, suffixes in CSV_GROUPS:
            for i, suffix in enumerate(suffixes):
                lookup[suffix] = (f"{arm}/{field}", i)
    targets: list[tuple[str, int]] = []
    for column, name in enumerate(header):
        if name not in lookup:
            raise CsvFormatError(
                f"{path}: unknown column {name!r} (column {column + 1}); accepted columns: "
                f"{_ACCEPTED}"
            )
        if name in header[:column]:
            raise CsvFormatError(f"{path}: column {name!r} appears twice")
        targets.append(lookup[name])
    if "t" not in header:
        raise CsvFormatError(f"{path}: missing required column 't' (seconds)")
    prefix = "" if single else "{arm}_"
    positioned = False
    for side in ARMS:
        for field, suffixes in CSV_GROUPS:
            names = [prefix.format(arm=side) + suffix for suffix in suffixes]
            given = [name for name in names if name in header]
            if given and len(given) < len(names):
                missing = [name for name in names if name not in header]
                raise CsvFormatError(
                    f"{path}: {field} given partially: has {', '.join(given)} but not "
                    f"{', '.join(missing)}"
                )
            positioned |= field == "tip_pos" and bool(given)
    if not positioned:
        wanted = (
            "x, y, z"
            if single
            else "left_x, left_y, left_z or right_x, right_y, right_z (single-arm: x, y, z)"
        )
        raise CsvFormatError(f"{path}: missing required position columns {wanted}")
    return targets


def _parse_table(path: Path, header: Sequence[str], lines: Sequence[list[str]]) -> np.ndarray:
    """Parses the data lines into an (N, len(header)) float64 array, empty/"nan" -> NaN."""
    values: list[list[float]] = []
    previous_t, previous_line = -math.inf, 0
    for line_no, cells in enumerate(lines, start=2):
        if not any(cell.strip() for cell in cells):
            continue  # blank line
        if len(cells) != len(header):
            raise CsvFormatError(
                f"{path}: line {line_no} has {len(cells)} cells, the header has {len(header)}"
            )
        row = []
        for name, cell in zip(header, cells, strict=True):
            text = cell.strip()
            try:
                row.append(float(text) if text else math.nan)
            except ValueError:
                raise CsvFormatError(
                    f"{path}: line {line_no}, column {name!r}: {text!r} is not a number"
                ) from None
        t = row[header.index("t")]
        if not math.isfinite(t):
            raise CsvFormatError(f"{path}: line {line_no}, column 't': {t} is not a finite time")
        if t <= previous_t:
            raise CsvFormatError(
                f"{path}: line {line_no}: t={t!r} s is not greater than t={previous_t!r} s on "
                f"line {previous_line}; t must increase"
            )
        previous_t, previous_line = t, line_no
        values.append(row)
    if len(values) < 2:
        raise CsvFormatError(f"{path}: {len(values)} data rows; at least 2 are needed")
    return np.array(values, dtype=np.float64)


def _median_rate(t: np.ndarray) -> float:
    """Returns 1 / median dt, Hz, rounded to 1e-6 Hz."""
    return round(1.0 / float(np.median(np.diff(t))), 6)
