"""The base of every error objnav reports to its users."""


class ObjnavError(Exception):
    """A known failure with a message fit to show as one line (file and problem).

    Every package's own base exception derives from this one, so the command line maps a
    single class to a one-line error and an exit code.
    """
