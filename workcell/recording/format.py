"""The versioned on-disk constants and the recording metadata (docs/recording-format.md).

Everything a reader without this package needs to know is here: the MCAP profile, the name of the
metadata record, the schema and message encodings, and :class:`RecordingMetadata`, whose JSON is
stored in the file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from workcell.recording.channels import ChannelSpec
from workcell.recording.exceptions import ChannelSpecError, RecordingFormatError

FORMAT_VERSION = 1  # bumped only for changes an older reader would misread; readers refuse newer
PROFILE = "workcell"  # MCAP header profile
METADATA_NAME = "workcell"  # MCAP metadata record holding {"json": <RecordingMetadata JSON>}
METADATA_JSON_KEY = "json"
SCHEMA_ENCODING = "workcell.channel+json"  # schema data: the ChannelSpec as JSON
MESSAGE_ENCODING = "workcell.float64"  # message data: a (k, width) block of little-endian float64
ROW_DTYPE = "<f8"  # little-endian IEEE-754 float64, rows stored C order (row-major)

DEFAULT_RATES: Mapping[str, float] = {
    "pose_hz": 1000.0,  # Phantom pose read rate
    "force_hz": 750.0,  # haptic force update rate
    "record_hz": 500.0,  # samples channel rate
    "state_hz": 10.0,  # state snapshot rate
}

_KNOWN_KEYS = (
    "format_version",
    "created_utc",
    "task",
    "operator",
    "seed",
    "model_sha256",
    "rates",
    "source",
    "labels",
    "present_fields",
    "settings",
)


def utc_now_iso() -> str:
    """Returns the current UTC time as ISO 8601 with seconds, e.g. "2025-01-31T12:00:00+00:00"."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def hash_model(mjcf_text: str) -> str:
    """Returns the SHA-256 hex digest of the MJCF model text (UTF-8), for ``model_sha256``."""
    return hashlib.sha256(mjcf_text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class RecordingMetadata:
    """What a demonstration is, stored as JSON in the file's ``workcell`` metadata record.

    Attributes:
        task: task name, e.g. "suture_throw".
        operator: who (or which scripted operator) performed it.
        seed: random seed of the run, if any.
        model_sha256: SHA-256 of the MJCF model text (see :func:`hash_model`).
        rates: nominal rates in Hz: pose_hz, force_hz, record_hz, state_hz.
        source: "workcell" for a simulated run, "csv:<file name>" for an import.
        labels: free-form JSON-able labels, e.g. scripted phase boundaries.
        present_fields: channel name -> names of the fields holding data (absent ones are NaN).
        settings: free-form JSON-able run settings needed for replay, e.g. teleop scaling.
        created_utc: ISO 8601 creation time, UTC.
        format_version: on-disk format version (:data:`FORMAT_VERSION` when written).
        extra: keys found in a file that this version does not know, kept so that a rewrite
            preserves them; readers also put ``recovered`` here.
    """

    task: str
    operator: str = ""
    seed: int | None = None
    model_sha256: str | None = None
    rates: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_RATES))
    source: str = "workcell"
    labels: Mapping[str, Any] = field(default_factory=dict)
    present_fields: Mapping[str, Sequence[str]] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)
    created_utc: str = field(default_factory=utc_now_iso)
    format_version: int = FORMAT_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Normalize containers so that a metadata read back from JSON compares equal.
        object.__setattr__(self, "rates", {str(k): float(v) for k, v in self.rates.items()})
        object.__setattr__(
            self, "present_fields", {str(k): tuple(v) for k, v in self.present_fields.items()}
        )
        object.__setattr__(self, "labels", dict(self.labels))
        object.__setattr__(self, "settings", dict(self.settings))
        object.__setattr__(self, "extra", dict(self.extra))

    def replace(self, **changes: Any) -> RecordingMetadata:
        """Returns a copy with ``changes`` applied (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    @property
    def recovered(self) -> bool:
        """True when this metadata comes from a recovered (truncated) file."""
        return bool(self.extra.get("recovered", False))

    def to_json_dict(self) -> dict[str, Any]:
        """Returns the JSON-able dict written to the file: known keys, then the ``extra`` keys."""
        data: dict[str, Any] = {
            "format_version": self.format_version,
            "created_utc": self.created_utc,
            "task": self.task,
            "operator": self.operator,
            "seed": self.seed,
            "model_sha256": self.model_sha256,
            "rates": dict(self.rates),
            "source": self.source,
            "labels": dict(self.labels),
            "present_fields": {k: list(v) for k, v in self.present_fields.items()},
            "settings": dict(self.settings),
        }
        for key, value in self.extra.items():
            data.setdefault(key, value)
        return data

    def to_json(self) -> str:
        """Returns the metadata as strict JSON; raises ValueError/TypeError if not JSON-able."""
        return json.dumps(self.to_json_dict(), allow_nan=False, sort_keys=False)

    @classmethod
    def from_json_dict(
        cls, data: Mapping[str, Any], *, origin: str = "metadata"
    ) -> RecordingMetadata:
        """Builds metadata from a file's JSON dict, keeping unknown keys in ``extra``.

        Args:
            data: the decoded JSON object.
            origin: where it came from (a file path), named in error messages.

        Raises:
            RecordingFormatError: a known key has the wrong type.
        """

        def get(key: str, kinds: tuple[type, ...], default: Any) -> Any:
            value = data.get(key, default)
            if isinstance(value, bool) or not isinstance(value, kinds):
                raise RecordingFormatError(
                    f"{origin}: metadata key {key!r} has the wrong type: {value!r}"
                )
            return value

        version = get("format_version", (int, type(None)), None)
        if version is None:
            raise RecordingFormatError(f"{origin}: metadata has no integer 'format_version'")
        try:
            present = {
                str(k): tuple(str(name) for name in v)
                for k, v in get("present_fields", (dict,), {}).items()
            }
            return cls(
                format_version=version,
                created_utc=get("created_utc", (str,), ""),
                task=get("task", (str,), ""),
                operator=get("operator", (str,), ""),
                seed=get("seed", (int, type(None)), None),
                model_sha256=get("model_sha256", (str, type(None)), None),
                rates=get("rates", (dict,), {}),
                source=get("source", (str,), ""),
                labels=get("labels", (dict,), {}),
                present_fields=present,
                settings=get("settings", (dict,), {}),
                extra={k: v for k, v in data.items() if k not in _KNOWN_KEYS},
            )
        except (TypeError, ValueError) as exc:
            raise RecordingFormatError(f"{origin}: malformed metadata: {exc}") from exc


def schema_json(spec: ChannelSpec) -> bytes:
    """Returns the MCAP schema data for ``spec``: its JSON plus the row dtype and layout."""
    data = spec.to_json()
    data.update(dtype=ROW_DTYPE, layout="row-major", width=spec.width)
    return json.dumps(data, sort_keys=False).encode("utf-8")


def spec_from_schema(data: bytes, *, origin: str) -> ChannelSpec:
    """Parses MCAP schema data written by :func:`schema_json`.

    Raises:
        RecordingFormatError: not JSON, an unknown dtype, or a malformed spec.
    """
    try:
        decoded = json.loads(data.decode("utf-8"))
        if decoded.get("dtype", ROW_DTYPE) != ROW_DTYPE:
            raise RecordingFormatError(
                f"{origin}: channel {decoded.get('name')!r} has dtype {decoded['dtype']!r}, "
                f"expected {ROW_DTYPE!r}"
            )
        return ChannelSpec.from_json(decoded)
    except (UnicodeDecodeError, json.JSONDecodeError, AttributeError, ChannelSpecError) as exc:
        raise RecordingFormatError(f"{origin}: malformed channel schema: {exc}") from exc
