"""Control-design toolkit with symbolic derivation.

The first subject is the time-varying leader-follower formation of Nourizadeh, Yousefi-Koma and Ayati
(backstepping controller BC and fuzzy adaptive FABC).  Data flows one way::

    symbolic (SymPy)  ->  proof checker, derivations/
                      ->  numeric laws -> simulation -> metrics -> report
                      ->  CasADi -> C
"""

__version__ = "0.1.0"
