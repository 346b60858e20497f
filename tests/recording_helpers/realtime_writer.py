"""Writes a demonstration in real time (500 Hz samples, 1000 Hz input, 10 Hz state) until killed.

Usage: PYTHONPATH=.:tests python tests/recording_helpers/realtime_writer.py OUT.mcap DURATION_S.
Prints "ready" once the file is open; every row is ``rows.row(spec, tick)``, so a test can check
what a killed run left behind.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from recording_helpers.rows import row as make_row
from recording_helpers.rows import specs
from workcell.recording import RecordingMetadata, RecordingWriter


def main() -> None:
    out, duration_s = Path(sys.argv[1]), float(sys.argv[2])
    samples, inputs, states = specs()
    metadata = RecordingMetadata(task="realtime", operator="test", seed=7)
    with RecordingWriter(out, metadata, [samples, inputs, states]) as writer:
        print("ready", flush=True)
        start = time.monotonic()
        tick = 0  # input ticks at 1000 Hz; samples every 2nd, state every 100th
        while tick / inputs.rate_hz <= duration_s:
            while tick / inputs.rate_hz <= time.monotonic() - start:
                writer.append("input", make_row(inputs, tick))
                if tick % 2 == 0:
                    writer.append("samples", make_row(samples, tick // 2))
                if tick % 100 == 0:
                    writer.append("state", make_row(states, tick // 100))
                tick += 1
            time.sleep(0.001)


if __name__ == "__main__":
    main()
