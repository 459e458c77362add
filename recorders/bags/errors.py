"""Errors of the bag import and export."""

from recorders.errors import RecorderError


class BagError(RecorderError):
    """A bag import or export that cannot be done as asked."""


class ProfileError(BagError):
    """A topic-mapping profile that does not validate (the message names the file and key)."""


class BagReadError(BagError):
    """A bag that is missing, foreign, damaged or unreadable (the message names the file)."""


class NothingToImportError(BagError):
    """The bags hold none of the topics the import needs."""


class ExportError(BagError):
    """A log that cannot be written as a ROS 2 bag."""


class ConversionError(BagError):
    """One message that cannot become its target type; counted and reported, never fatal."""
