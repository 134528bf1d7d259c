"""The few distribution quantiles the engine needs, from ``scipy.special`` (imported on first use: ``scipy.stats``
alone costs a second at start-up)."""

from __future__ import annotations


def chi2_ppf(q: float, nu: float) -> float:
    """Quantile ``q`` of the χ² distribution with ``nu`` degrees of freedom."""
    from scipy.special import gammaincinv

    return 2.0 * float(gammaincinv(nu / 2.0, q))


def chi2_isf(p: float, nu: float) -> float:
    """Value exceeded with probability ``p`` by a χ² variable with ``nu`` degrees of freedom."""
    from scipy.special import gammainccinv

    return 2.0 * float(gammainccinv(nu / 2.0, p))


def gamma_median(k: float) -> float:
    """Median of the Gamma(k, 1) distribution."""
    from scipy.special import gammaincinv

    return float(gammaincinv(k, 0.5))


def t_ppf(q: float, df: float) -> float:
    """Quantile ``q`` of Student's t distribution with ``df`` degrees of freedom."""
    from scipy.special import stdtrit

    return float(stdtrit(df, q))
