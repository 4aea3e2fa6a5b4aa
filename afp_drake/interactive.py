"""What the notebooks share: the one quick/headless switch, and a live Meshcat loop that
stops by itself when nobody is there.

    from afp_drake.interactive import QUICK, live_loop

`AFP_QUICK=1` (set by `make test` for the notebooks) shortens every horizon; the same
cells run either way.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable


def quick_mode() -> bool:
    """True when the notebooks run under test (`AFP_QUICK=1`): short horizons."""
    return os.environ.get("AFP_QUICK", "0") == "1"


QUICK = quick_mode()


def live_loop(
    meshcat,
    on_run: Callable[[], None],
    *,
    run_button: str = "Run",
    stop_button: str = "Stop",
    idle_timeout_s: float = 60.0,
    poll_s: float = 0.1,
    clock: Callable[[], float] = time.monotonic,
) -> str:
    """Calls `on_run()` each time `run_button` is pressed in Meshcat, until `stop_button`
    is pressed or no browser has been connected for `idle_timeout_s` (a notebook run
    headless never waits for input). Adds both buttons; returns why it stopped."""
    meshcat.AddButton(run_button)
    meshcat.AddButton(stop_button)
    runs = meshcat.GetButtonClicks(run_button)
    last_seen = clock()
    try:
        while True:
            if meshcat.GetButtonClicks(stop_button) > 0:
                return "stopped"
            if meshcat.GetNumActiveConnections() > 0:
                last_seen = clock()
            elif clock() - last_seen > idle_timeout_s:
                return f"nobody connected for {idle_timeout_s:g} s"
            clicks = meshcat.GetButtonClicks(run_button)
            if clicks > runs:
                runs = clicks
                on_run()
            time.sleep(poll_s)
    except KeyboardInterrupt:
        return "interrupted"
    finally:
        meshcat.DeleteButton(run_button)
        meshcat.DeleteButton(stop_button)
