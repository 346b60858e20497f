"""Channel schemas: named float64 columns at a fixed rate, and the standard workcell channels.

A channel is a table whose rows are float64 vectors. Its :class:`ChannelSpec` names the columns
in groups (:class:`FieldSpec`), each with a width and a unit; the first field is always the time
``t`` in seconds. The spec is stored in the file's MCAP schema record, so a reader needs no table
of layouts in code.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from workcell.recording.exceptions import ChannelSpecError, UnknownFieldError

ARMS = ("left", "right")

SAMPLES = "samples"  # the recorded tip poses, forces and gripper openings, at the record rate
INPUT = "input"  # the Phantom device readings, at the device rate; enough for bit-exact replay
STATE = "state"  # MuJoCo's integration state and the controller state, for seeking and forking

RECORD_HZ = 500.0  # Hz, rate of the samples channel
PHANTOM_HZ = 1000.0  # Hz, the Phantom Omni servo rate
STATE_HZ = 10.0  # Hz, minimum rate of full-state snapshots


@dataclass(frozen=True)
class FieldSpec:
    """A named group of columns in a channel row.

    Attributes:
        name: e.g. "t" or "left/tip_pos".
        width: number of columns, >= 0 (a run-time sized field may be empty).
        unit: e.g. "s", "m", "wxyz", "N", "1" (unitless).
        description: what the columns hold, with the frame.
    """

    name: str
    width: int
    unit: str
    description: str = ""

    def to_json(self) -> dict[str, Any]:
        """Returns the JSON-able dict stored in the schema record."""
        return {
            "name": self.name,
            "width": self.width,
            "unit": self.unit,
            "description": self.description,
        }


@dataclass(frozen=True)
class ChannelSpec:
    """The layout of one channel: its name, nominal rate and fields.

    Attributes:
        name: channel name, e.g. "samples".
        rate_hz: nominal row rate, Hz.
        fields: the row's column groups in order; the first is ``t`` (width 1, seconds).
    """

    name: str
    rate_hz: float
    fields: tuple[FieldSpec, ...]

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise ChannelSpecError(f"channel name {self.name!r} must be non-empty without '/'")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ChannelSpecError(f"channel {self.name!r}: rate_hz {self.rate_hz!r} must be > 0")
        if not self.fields or self.fields[0] != FieldSpec("t", 1, "s", self.fields[0].description):
            first = self.fields[0] if self.fields else None
            raise ChannelSpecError(
                f"channel {self.name!r}: first field must be 't' (width 1, unit 's'), got {first}"
            )
        seen: set[str] = set()
        for field in self.fields:
            if field.name in seen:
                raise ChannelSpecError(f"channel {self.name!r}: field {field.name!r} repeated")
            if isinstance(field.width, bool) or not isinstance(field.width, int) or field.width < 0:
                raise ChannelSpecError(
                    f"channel {self.name!r}: field {field.name!r} width {field.width!r} "
                    "must be >= 0"
                )
            seen.add(field.name)

    @property
    def width(self) -> int:
        """Number of float64 columns in a row (the sum of the field widths)."""
        return sum(field.width for field in self.fields)

    @property
    def field_names(self) -> tuple[str, ...]:
        """The field names in row order."""
        return tuple(field.name for field in self.fields)

    def field(self, name: str) -> FieldSpec:
        """Returns the field called ``name``; raises UnknownFieldError listing the fields."""
        for field in self.fields:
            if field.name == name:
                return field
        raise UnknownFieldError(
            f"channel {self.name!r} has no field {name!r}; fields: {', '.join(self.field_names)}"
        )

    def slice(self, field_name: str) -> slice:
        """Returns the columns of ``field_name`` in a row, e.g. ``slice(1, 4)`` for a position."""
        start = 0
        for field in self.fields:
            if field.name == field_name:
                return slice(start, start + field.width)
            start += field.width
        self.field(field_name)  # raises with the list of fields
        raise AssertionError("unreachable")

    def __iter__(self) -> Iterator[FieldSpec]:
        return iter(self.fields)

    def to_json(self) -> dict[str, Any]:
        """Returns the JSON-able dict stored in the MCAP schema record."""
        return {
            "name": self.name,
            "rate_hz": self.rate_hz,
            "fields": [field.to_json() for field in self.fields],
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ChannelSpec:
        """Builds a spec from :meth:`to_json` output; raises ChannelSpecError when malformed."""
        try:
            fields = tuple(
                FieldSpec(
                    name=str(f["name"]),
                    width=int(f["width"]),
                    unit=str(f["unit"]),
                    description=str(f.get("description", "")),
                )
                for f in data["fields"]
            )
            return cls(name=str(data["name"]), rate_hz=float(data["rate_hz"]), fields=fields)
        except (KeyError, TypeError, ValueError) as exc:
            raise ChannelSpecError(f"malformed channel spec {data!r}: {exc!r}") from exc


def _time_field() -> FieldSpec:
    return FieldSpec("t", 1, "s", "simulation time of the row")


def sample_channel(rate_hz: float = RECORD_HZ) -> ChannelSpec:
    """Returns the ``samples`` channel: per arm tip pose, tip force, grip, tissue distance."""
    fields = [_time_field()]
    for arm in ARMS:
        fields += [
            FieldSpec(f"{arm}/tip_pos", 3, "m", f"{arm} instrument tip position, world frame"),
            FieldSpec(f"{arm}/tip_quat", 4, "wxyz", f"{arm} tip orientation, world from tip"),
            FieldSpec(f"{arm}/force", 3, "N", f"{arm} force on the tip, instrument frame"),
            FieldSpec(f"{arm}/grip", 1, "1", f"{arm} jaw opening: 0 closed ... 1 fully open"),
            FieldSpec(f"{arm}/tissue_distance", 1, "m", f"{arm} tip distance to the tissue"),
            FieldSpec(f"{arm}/limited", 1, "1", f"{arm} 1 if teleoperation clamped the target"),
        ]
    return ChannelSpec(SAMPLES, rate_hz, tuple(fields))


def input_channel(rate_hz: float = PHANTOM_HZ) -> ChannelSpec:
    """Returns the ``input`` channel: per arm Phantom pose, gripper button and clutch."""
    fields = [_time_field()]
    for arm in ARMS:
        fields += [
            FieldSpec(f"{arm}/phantom_pos", 3, "m", f"{arm} Phantom stylus position, device frame"),
            FieldSpec(f"{arm}/phantom_quat", 4, "wxyz", f"{arm} stylus orientation, device frame"),
            FieldSpec(f"{arm}/button", 1, "1", f"{arm} 1 while the gripper close button is held"),
            FieldSpec(f"{arm}/clutch", 1, "1", f"{arm} 1 while the clutch is pressed"),
        ]
    return ChannelSpec(INPUT, rate_hz, tuple(fields))


def state_channel(
    state_width: int, controller_width: int, rate_hz: float = STATE_HZ
) -> ChannelSpec:
    """Returns the ``state`` channel: MuJoCo's full integration state and the controller state.

    Args:
        state_width: length S of MuJoCo's full integration state vector (mjSTATE_INTEGRATION).
        controller_width: length C of the teleoperation runtime's controller state.
        rate_hz: snapshot rate, Hz (at least 10).
    """
    fields = (
        _time_field(),
        FieldSpec("state", state_width, "mixed", "MuJoCo full integration state"),
        FieldSpec("controller", controller_width, "mixed", "teleoperation controller state"),
    )
    return ChannelSpec(STATE, rate_hz, fields)
