"""usr_rs: simulator and analysis toolkit for planar underwater snake robots (USRs).

Table of contents (one concept per module):

- :mod:`usr_rs.params`     -- parameter dataclasses (Table I, Table II) with units
- :mod:`usr_rs.current`    -- ocean-current models V(t) with derivatives
- :mod:`usr_rs.model`      -- control-oriented model, eq. (10), batched over cases
- :mod:`usr_rs.controllers`-- joint (13), velocity (15-19), guidance/attitude (24-30), position (44)
- :mod:`usr_rs.scenarios`  -- named, runnable studies (``paper-ideal`` ...)
- :mod:`usr_rs.results`    -- the result contract: ``result.npz`` + ``summary.json``
- :mod:`usr_rs.cli`        -- the ``usr-rs`` command line
"""

from usr_rs._core import __version__

__all__ = ["__version__"]
