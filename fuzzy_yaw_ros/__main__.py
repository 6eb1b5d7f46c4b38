"""`python -m fuzzy_yaw_ros`: the `fuzzy-yaw` command (entry.py holds signals while it imports)."""

import sys

from .entry import fuzzy_yaw

if __name__ == '__main__':
    sys.exit(fuzzy_yaw())
