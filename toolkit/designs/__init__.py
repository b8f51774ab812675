"""The package's own design files (:mod:`toolkit.control.design`): ``bc.py`` and ``fabc.py``, the paper's controllers
written
the way a user writes one.  ``fabc simulate --controller NAME`` finds a file of this folder by its name."""
