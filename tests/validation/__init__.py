"""Validation against a known truth: the source paper's Figs 4–7 reproduced, accuracy on FE examples, and the
calibration of the confidence intervals by Monte Carlo. Fast versions run in ``make test``, full ones with
``pytest -m slow`` (``make validate``); ``scripts/validate.py`` prints the tables and draws the figures."""
