"""Richardson extrapolation (impactdem.reference.richardson): exact on f0 + C h^p for any level
ratios, honest error estimates on sequences with a higher-order term, refusals outside the
asymptotic range."""

import math

import pytest

from impactdem.reference.richardson import observed_order, richardson


@pytest.mark.parametrize("p", [0.7, 1.0, 1.5, 2.0, 3.0])
@pytest.mark.parametrize("h", [(1 / 8, 1 / 12, 1 / 16), (0.4, 0.25, 0.1), (1 / 16, 1 / 8, 1 / 12)])
def test_exact_for_a_single_power(p, h):
    """f = 7.35 - 0.9 h^p: order and limit to 1e-9 (root-finding tolerance 1e-12 on p)."""
    f = [7.35 - 0.9 * x**p for x in h]
    ex = richardson(h, f)
    assert ex.order == pytest.approx(p, rel=1e-8)
    assert ex.value == pytest.approx(7.35, rel=1e-9)
    assert ex.finest == pytest.approx(7.35 - 0.9 * min(h) ** p)


def test_error_estimate_covers_the_true_error_with_a_second_term():
    """f = 1 + h + 5 h^2 at h = 1/4 .. 1/16: the finest triple's limit is off by O(h^2); the
    four-level estimate must cover the true error (and not exceed the finest-level error by more
    than a factor of 3, i.e. it is informative)."""
    h = [1 / 4, 1 / 6, 1 / 8, 1 / 12, 1 / 16]
    f = [1 + x + 5 * x * x for x in h]
    ex = richardson(h, f)
    true = abs(ex.value - 1.0)
    assert true <= ex.error
    assert ex.error < 3 * abs(f[-1] - 1.0)
    assert abs(ex.value - 1.0) < abs(f[-1] - 1.0)  # extrapolation beats the finest level


def test_three_levels_report_the_whole_correction_as_error():
    ex = richardson([0.3, 0.2, 0.1], [1.3, 1.2, 1.1])
    assert ex.value == pytest.approx(1.0)
    assert ex.error == pytest.approx(0.1)
    assert ex.relative_error == pytest.approx(0.1)


def test_refuses_non_monotone_and_too_slow_sequences():
    with pytest.raises(ValueError, match="not monotone"):
        observed_order([0.3, 0.2, 0.1], [1.0, 1.2, 1.1])
    # increments that shrink more slowly than any positive power (log-like growth)
    h = [1 / 16, 1 / 20, 1 / 24]
    f = [math.log(1 / x) for x in h]
    with pytest.raises(ValueError, match="outside"):
        richardson(h, [-v for v in f])
    with pytest.raises(ValueError, match="at least three"):
        richardson([0.2, 0.1], [1.0, 1.1])
