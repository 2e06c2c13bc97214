"""Helpers shared by the reproduction items of every chapter (one home for each)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import control
import numpy as np
from numpy.typing import NDArray

from vvtlab.experiments._checklist import Claim, ItemContext
from vvtlab.experiments._tf import half_ulp, tf_coefficients

__all__ = ["ROW_SLACK", "bode_figure", "coefficient_claims", "coefficient_pairs", "figure",
           "fmt_number", "fmt_signed", "or_nan", "pct_text", "poles_text", "ratio",
           "row_count_claim", "s_poles"]

#: Rows of a thesis table that may disagree with the thesis's count before a "k of n rows"
#: claim fails: one, since vvtlab's 1 °CA measurement resolution can swap a near tie.
ROW_SLACK = 1


def fmt_number(x: float | None, digits: int = 4, missing: str = "n/a") -> str:
    """``x`` to ``digits`` significant digits; ``missing`` for None or a non-finite value."""
    return f"{x:.{digits}g}" if x is not None and np.isfinite(x) else missing


def fmt_signed(x: float, digits: int = 2) -> str:
    """``x`` with its sign and ``digits`` decimals (a tracking error, °CA)."""
    return f"{x:+.{digits}f}"


def or_nan(x: float | None) -> float:
    """A metric that did not happen (``None``: never reached 90 %, never settled) as NaN,
    so every comparison with it is false and ``ItemResult.values`` stays numeric."""
    return float("nan") if x is None else float(x)


def s_poles(model: control.StateSpace, *, drop_negative_real: bool = False,
            sort: Literal["magnitude", "complex"] = "magnitude") -> NDArray[np.complex128]:
    """Poles in the s-plane: a discrete model's poles mapped by log(z)/dt.

    ``drop_negative_real`` leaves out discrete poles near the negative real axis
    (|arg z| ≥ 0.9π: the Nyquist / lumped-delay modes, which have no real continuous
    image); ``sort`` orders by ``|s|`` or as :func:`numpy.sort_complex`.
    """
    if sort not in ("magnitude", "complex"):
        raise ValueError(f"s_poles: sort must be 'magnitude' or 'complex', got {sort!r}")
    p = np.asarray(model.poles(), dtype=complex)
    if model.dt not in (0, None):
        if drop_negative_real:
            p = p[np.abs(np.angle(p)) < 0.9 * np.pi]
        p = np.log(p) / float(model.dt)
    return p[np.argsort(np.abs(p))] if sort == "magnitude" else np.sort_complex(p)


def coefficient_pairs(k: control.StateSpace, num_printed: Sequence[str],
                      den_printed: Sequence[str], *, sign: int
                      ) -> tuple[list[tuple[str, float, str]], bool, float]:
    """vvtlab's transfer-function coefficients of ``k`` (times ``sign`` in the numerator)
    beside the printed ones: ``(label, vvtlab, printed)`` per coefficient ("num s^2",
    "den s^0"...), whether the counts agree, and ``max |den|`` (the scale of a zero)."""
    num, den = tf_coefficients(k)
    num = sign * num
    pairs = [(f"num s^{len(num_printed) - 1 - i}", float(g), p)
             for i, (g, p) in enumerate(zip(num, num_printed, strict=False))]
    pairs += [(f"den s^{len(den_printed) - 1 - i}", float(g), p)
              for i, (g, p) in enumerate(zip(den, den_printed, strict=False))]
    same = num.size == len(num_printed) and den.size == len(den_printed)
    return pairs, same, float(np.abs(den).max())


def coefficient_claims(label: str, pairs: Sequence[tuple[str, float, str]], *,
                       scale: float) -> list[Claim]:
    """One ``match`` claim per printed coefficient ``(name, vvtlab, printed)``: within
    0.5 % (the design issue's tolerance) or half a unit of the last printed digit,
    whichever is larger; a printed 0 within ``1e-9 * scale`` (round-off)."""
    out = []
    for name, got, printed in pairs:
        ref = float(printed)
        if ref == 0.0:
            out.append(Claim(f"{label} {name}", vvtlab=got, thesis=0.0, rule="within",
                             bound=1e-9 * scale, kind="match",
                             reason="printed as an exact 0: round-off of the polynomial "
                                    "conversion only (1e-9 of the largest coefficient)"))
            continue
        tol = max(0.005 * abs(ref), half_ulp(printed) * (1 + 1e-9))
        out.append(Claim(f"{label} {name}", vvtlab=got, thesis=ref, rule="within", bound=tol,
                         kind="match",
                         reason=f"0.5 % of the printed {printed}, or half a unit of its last "
                                "printed digit where the print carries fewer digits"))
    return out


def row_count_claim(name: str, vvtlab: int, thesis: int, *, rows: int,
                    what: str = "") -> Claim:
    """``vvtlab`` rows of ``rows`` show the thesis's pattern; passes at the thesis's own
    count less :data:`ROW_SLACK` (never above ``rows``)."""
    bound = max(0, min(rows, thesis) - ROW_SLACK)
    return Claim(name, vvtlab=vvtlab, thesis=thesis, rule="at_least", bound=bound,
                 reason=(f"the thesis's own count ({thesis}/{rows}) less {ROW_SLACK}: vvtlab's "
                         "1 °CA resolution can swap one near tie" + (f"; {what}" if what else "")))


def ratio(a: float | None, b: float | None) -> float:
    """``a / b``, NaN when either is missing (a step that never reached 90 %)."""
    return float("nan") if a is None or b is None or b == 0 else a / b

def pct_text(a: float, b: float) -> str:
    """``a`` against ``b`` as a signed percentage (``"+1.2 %"``), ``"n/a"`` if undefined."""
    return f"{100.0 * (a / b - 1.0):+.1f} %" if b != 0 and np.isfinite(a) else "n/a"

def figure(ctx: ItemContext, name: str, draw: Callable[[Any], Any]) -> tuple[str, ...]:
    """Draw one figure into ``ctx.out_dir/figures/name`` if figures are wanted."""
    if not ctx.figures:
        return ()
    (ctx.out_dir / "figures").mkdir(parents=True, exist_ok=True)
    draw(ctx.out_dir / "figures" / name)
    return (f"figures/{name}",)

def poles_text(p: Any) -> str:
    """Poles as text; a conjugate pair as ``a±bj``.  A discrete pole on the negative real
    axis maps to ``log|z|/dt + j pi/dt`` (no conjugate) and is shown as ``a+bj``."""
    zs = np.asarray(p, dtype=complex).reshape(-1)
    out = []
    for z in zs:
        tol = 1e-6 * max(1.0, abs(z))
        if abs(z.imag) < tol:
            out.append(f"{z.real:.3g}")
        elif z.imag > 0:
            paired = bool(np.any(np.abs(zs - np.conj(z)) < 1e-6 * max(1.0, abs(z))))
            out.append(f"{z.real:.3g}{'±' if paired else '+'}{z.imag:.3g}j")
    return ", ".join(out)

def bode_figure(ctx: ItemContext, name: str, f: NDArray[np.float64],
                curves: Mapping[str, Any], title: str) -> tuple[str, ...]:
    """A Bode figure of ``curves`` (frequency responses at ``f`` Hz), the thesis's dashed."""

    def draw(path: Any) -> None:
        from vvtlab.plotting import plot_bode_curves

        plot_bode_curves(f, dict(curves), path=path, title=title,
                         styles={k: "--" for k in curves if k.startswith("thesis")})

    return figure(ctx, name, draw)
