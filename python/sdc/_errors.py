"""Exceptions of the sdc package: one class per library status (sdc/status.h).

Every failure the library reports is an ``sdc.Error``, and also the built-in exception a Python
user expects: invalid arguments and malformed or unsupported data are ``ValueError``, file
failures ``OSError`` (with ``filename`` set), allocation failures ``MemoryError``. Each carries
``status`` (the library's ``SDC_ERR_*`` name), ``line`` (1-based line of a text file, 0 when not
applicable) and ``offset`` (byte offset into a file, -1 when not applicable).
"""


class Error(Exception):
    """A failure reported by the sdc library (status, line, offset attributes)."""

    status = "SDC_ERR_UNKNOWN"
    line = 0
    offset = -1

    def __str__(self):
        return str(self.args[0]) if self.args else ""


class InvalidError(Error, ValueError):
    """SDC_ERR_INVALID: an argument is invalid (out of range, inconsistent sizes)."""

    status = "SDC_ERR_INVALID"


class FormatError(Error, ValueError):
    """SDC_ERR_FORMAT: input data is malformed (truncated, bad header, bad index)."""

    status = "SDC_ERR_FORMAT"


class NumericError(Error, ValueError):
    """SDC_ERR_NUMERIC: input holds NaN or infinity, or a computation lost all precision."""

    status = "SDC_ERR_NUMERIC"


class UnsupportedError(Error, ValueError):
    """SDC_ERR_UNSUPPORTED: well-formed input sdc does not handle (e.g. an integer .npy)."""

    status = "SDC_ERR_UNSUPPORTED"


class RangeError(Error, ValueError):
    """SDC_ERR_RANGE: a size exceeds what sdc accepts (more than 2^31 grid nodes, ...)."""

    status = "SDC_ERR_RANGE"


class FileError(Error, OSError):
    """SDC_ERR_IO: a file could not be opened, read, written or renamed (filename: the path)."""

    status = "SDC_ERR_IO"

    def __str__(self):
        # OSError's str() would print "[Errno None] None: 'path'" once filename is set; the
        # library's message already names the path and the system error.
        return str(self.args[0]) if self.args else ""


class NoMemoryError(Error, MemoryError):
    """SDC_ERR_NOMEM: an allocation failed."""

    status = "SDC_ERR_NOMEM"
