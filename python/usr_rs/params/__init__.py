"""Parameter sets with units, validation and JSON round-trip (see :mod:`usr_rs.params.base`)."""

from usr_rs.params.base import Params, param
from usr_rs.params.hifi import TableII, TableIIWeakCurrent
from usr_rs.params.ideal import TableI

__all__ = ["Params", "param", "TableI", "TableII", "TableIIWeakCurrent"]
