"""The notebooks' live Meshcat loop never waits for nobody, and obeys its buttons."""

import time

import msgpack
from pydrake.geometry import Meshcat

from afp_drake.interactive import live_loop


def _press(meshcat: Meshcat, name: str) -> None:
    """What Meshcat's page sends when a button is clicked."""
    meshcat._InjectWebsocketMessage(message=msgpack.packb({"type": "button", "name": name}))


def test_live_loop_ends_when_nobody_is_connected():
    meshcat = Meshcat()
    calls = []
    t0 = time.monotonic()
    why = live_loop(meshcat, lambda: calls.append(1), idle_timeout_s=0.3, poll_s=0.02)
    assert why.startswith("nobody connected") and calls == []
    assert time.monotonic() - t0 < 5.0


def test_live_loop_runs_on_run_and_stops_on_stop():
    meshcat = Meshcat()
    calls = []
    ticks = iter(range(10_000))

    def clock():  # the loop reads the clock once a poll: the "user" acts on given polls
        tick = next(ticks)
        if tick == 5:
            _press(meshcat, "Run")
        elif tick == 10:
            _press(meshcat, "Stop")
        return 0.0  # never idle: only the Stop button can end this loop

    why = live_loop(meshcat, lambda: calls.append(1), idle_timeout_s=1.0, poll_s=0.0, clock=clock)
    assert why == "stopped" and calls == [1]
