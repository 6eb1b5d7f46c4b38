"""One-line descriptions of the problems met while reading."""


def one_line(exc):
    """'Kind: text' of an exception on one line (its text may span lines)."""
    text = ' '.join(str(exc).split())
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__
