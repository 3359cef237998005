"""The one exception the bag tools raise for bad input or unwritable output."""


class BagError(Exception):
    """A bag cannot be read or written; the message names the file and the problem."""
