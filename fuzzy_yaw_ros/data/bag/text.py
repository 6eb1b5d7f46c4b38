"""One-line descriptions of the problems met while reading."""


def one_line(exc):
    """Return an exception's text on one line (no class name: users read it)."""
    return ' '.join(str(exc).split()) or 'unreadable data'
