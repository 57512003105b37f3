"""A Ctrl-C that arrives after a console command finished (while the interpreter shuts down)
does not turn a complete result into exit -2 (issue 33); during the command it still aborts."""

from __future__ import annotations

import subprocess
import sys


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )


def test_sigint_after_the_command_returned_is_ignored() -> None:
    # `gesturedata --help` done, then SIGINT as the process goes down: exit 0, nothing printed
    code = (
        "import os, signal, sys, time\n"
        "from gesturedata.cli import main\n"
        "sys.argv = ['gesturedata', '--help']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit as e:\n"
        "    assert e.code in (0, None), e.code\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "time.sleep(0.2)\n"
    )
    res = _run(code)
    assert res.returncode == 0, (res.returncode, res.stderr[-500:])
    assert "KeyboardInterrupt" not in res.stderr


def test_without_the_console_entry_sigint_still_interrupts() -> None:
    # main(argv) from Python (tests, notebooks) leaves the caller's SIGINT handling alone
    code = (
        "import os, signal, time\n"
        "from gesturedata.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "time.sleep(0.2)\n"
    )
    res = _run(code)
    assert res.returncode != 0 and "KeyboardInterrupt" in res.stderr
