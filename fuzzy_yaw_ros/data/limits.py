"""Read limits for recordings (no heavy imports: the command-line parser uses them)."""

MIB = 1 << 20
# The most a MESSAGE-compressed message may inflate to (--max-message-mib); an
# MCAP chunk may hold twice that, and never more than it declares.
DEFAULT_MAX_MESSAGE_MIB = 64
DEFAULT_MAX_MESSAGE_BYTES = DEFAULT_MAX_MESSAGE_MIB * MIB
