"""Figures (matplotlib, Agg backend-safe): :mod:`.ideal` — Fig. 5 of the ideal case."""
