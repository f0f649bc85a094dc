"""The one error type of the bag package."""


class BagError(Exception):
    """A bag could not be written or read; the message is one sentence saying why."""
