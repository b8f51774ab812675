"""Run the fabc CLI with a pause inside a fork's after-fork hook in the parent: the fault tests' fork hook.

usage: python pause_in_fork.py FUNCTION READY_FILE SECONDS -- fabc-arguments...

At the first fork in the main thread whose Python stack holds a frame of a function named FUNCTION (``submit``,
``_run_compiler``, ``spawn`` ...), the parent's after-fork hook creates READY_FILE and sleeps SECONDS.  A signal sent
then has its Python handler run inside the hook, where CPython drops the exception it raises, unless the fork is
made with the stop signals blocked (toolkit.core.workers.signals_blocked): the race issue 32 saw, made certain.
"""

import os
import sys
import threading
import time
from pathlib import Path

function, ready, seconds = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3])
args = sys.argv[sys.argv.index("--") + 1:]
done = False


def _on_stack(name: str) -> bool:
    frame = sys._getframe(2)
    while frame is not None:
        if frame.f_code.co_name == name:
            return True
        frame = frame.f_back
    return False


def after_fork_in_parent() -> None:
    global done
    if done or threading.current_thread() is not threading.main_thread() or not _on_stack(function):
        return
    done = True
    ready.write_text("ready")
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:  # bytecode runs here: a pending signal's handler runs inside this hook
        time.sleep(0.01)


os.register_at_fork(after_in_parent=after_fork_in_parent)

from toolkit.cli import main  # noqa: E402

sys.exit(main(args))
