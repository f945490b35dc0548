"""``validate``: the paper's claims, number by number, against this implementation.

Modules, imported one way (``validation -> {estimators, figures} -> rows``, no circle):

- ``rows``: the ``Row`` record of the table;
- ``estimators``: rows 1-3 (the TRE against eqs. 28-30 and the gains of Fig. 3);
- ``validation``: ``Validation``, which runs the closed-loop cases once and derives rows 4-9;
- ``figures``: figures like the paper's Figs. 4-10 from those runs.
"""

from .rows import Row
from .validation import GridCase, Validation

__all__ = ["GridCase", "Row", "Validation"]
