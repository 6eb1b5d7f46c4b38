"""Progress reporting: one convention for every long-running command.

Library functions take `progress`, a factory called like tqdm(total=..., desc=...,
unit=...) that returns a bar with update(n) and close(), or None for silence.
Commands pass terminal_progress(): a bar on a terminal, nothing in pipes and CI.
"""

import sys


def terminal_progress():
    """A tqdm factory when stderr is a terminal, else None (quiet in pipes and CI)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return lambda **kw: tqdm(file=sys.stderr, mininterval=0.5, **kw)
