"""Time on the package's clocks: integer nanoseconds, from parameters given in seconds."""

#: "Never" on an int64 nanosecond clock, far enough from the limits that differences stay exact.
NEVER = -(2 ** 62)


def seconds_to_ns(seconds):
    """Return ``seconds`` as integer nanoseconds."""
    return int(round(seconds * 1e9))
