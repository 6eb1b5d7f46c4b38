"""The `fuzzy-yaw` executable (also `python -m fuzzy_yaw_ros`).

SIGINT and SIGTERM are held while the command modules import (numpy turns a
Ctrl-C inside its own import into an ImportError traceback) and released in
cli.main, where an interruption ends in one line and exit status 130 / 143.
"""

import signal
import sys


def main():
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    from .cli import main as run_command
    return run_command(release_signals=held)


if __name__ == '__main__':
    sys.exit(main())
