"""Test-wide settings. Network safety first: every rclpy process started by
the tests (in-process or as a child) discovers peers on localhost only and
uses a domain id of its own, so parallel runs never meet."""

import os
import sys
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A test-specific domain: .ci/run sets one; otherwise derive one from the pid
# (ids 1-101: clear of the default 0, inside the range ROS 2 documents as safe).
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
