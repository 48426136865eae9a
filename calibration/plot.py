"""The fit as a PNG, drawn with PIL: data, fitted law (linear or monotone, its knots marked) with its 95 % band,
and residuals below."""

from __future__ import annotations

import io
import math
import os

import numpy as np
from PIL import Image, ImageDraw

from calibration.atomic_write import atomic_write

RUN_COLOURS = [(31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14), (140, 86, 75), (23, 190, 207),
               (188, 189, 34), (227, 119, 194)]


class _Axes:
    def __init__(self, draw, box, xlim, ylim):
        self.d, self.box, self.xlim, self.ylim = draw, box, xlim, ylim

    def px(self, x, y):
        (x0, y0, x1, y1), (a, b), (c, d) = self.box, self.xlim, self.ylim
        return x0 + (x - a) / (b - a) * (x1 - x0), y1 - (y - c) / (d - c) * (y1 - y0)

    def frame(self, xlabel, ylabel, title=""):
        x0, y0, x1, y1 = self.box
        self.d.rectangle(self.box, outline=(0, 0, 0))
        for v in _ticks(*self.xlim):
            X, _ = self.px(v, self.ylim[0])
            self.d.line([(X, y1), (X, y1 + 5)], fill=(0, 0, 0))
            self.d.line([(X, y0), (X, y1)], fill=(232, 232, 232))
            self.d.text((X - 10, y1 + 8), f"{v:g}", fill=(0, 0, 0))
        for v in _ticks(*self.ylim):
            _, Y = self.px(self.xlim[0], v)
            self.d.line([(x0 - 5, Y), (x0, Y)], fill=(0, 0, 0))
            self.d.line([(x0, Y), (x1, Y)], fill=(232, 232, 232))
            self.d.text((x0 - 45, Y - 6), f"{v:g}", fill=(0, 0, 0))
        self.d.rectangle(self.box, outline=(0, 0, 0))
        self.d.text(((x0 + x1) / 2 - 40, y1 + 24), xlabel, fill=(0, 0, 0))
        self.d.text((x0 - 45, y0 - 20), ylabel, fill=(0, 0, 0))
        if title:
            self.d.text((x0 + 120, y0 - 20), title, fill=(0, 0, 0))

    def polyline(self, xs, ys, fill, width=2):
        self.d.line([self.px(x, y) for x, y in zip(xs, ys)], fill=fill, width=width)

    def dot(self, x, y, fill, r=4, cross=False):
        X, Y = self.px(x, y)
        if cross:
            self.d.line([(X - r, Y - r), (X + r, Y + r)], fill=fill, width=2)
            self.d.line([(X - r, Y + r), (X + r, Y - r)], fill=fill, width=2)
        else:
            self.d.ellipse([X - r, Y - r, X + r, Y + r], fill=fill)


def _ticks(lo, hi, n=6):
    span = hi - lo
    step = 10 ** math.floor(math.log10(span / n))
    for m in (1, 2, 5, 10):
        if span / (step * m) <= n:
            step *= m
            break
    return [v for v in np.arange(math.ceil(lo / step) * step, hi + 1e-9, step)]


def plot_fit(path: str | os.PathLike, res) -> None:
    """Write the PNG of a :class:`calibration.fit.FitResult`: angle (degrees) against width (mm)."""
    cal, p = res.calibration, res.points
    W, H = 1000, 820
    img = Image.new("RGB", (W, H), (255, 255, 255))
    d = ImageDraw.Draw(img)
    w = p.width_mm
    xlim = (max(0.0, w.min() - 0.1 * np.ptp(w) - 0.1), w.max() + 0.1 * np.ptp(w) + 0.1)
    ws = np.linspace(*xlim, 100)
    fit_deg = np.degrees(cal.angle_rad(ws))
    mean_sd = np.asarray(cal.angle_fit_sd_rad(ws))
    from calibration.law_model import LawModel
    from calibration.widths import t975

    q = t975(cal.dof)
    pred_sd = np.asarray(cal.angle_sd_rad(ws))
    ang = np.degrees(p.angle_rad)
    ylo = min(ang.min(), fit_deg.min() - np.degrees(q * pred_sd.max())) - 5
    yhi = max(ang.max(), fit_deg.max() + np.degrees(q * pred_sd.max())) + 5
    top = _Axes(d, (90, 50, W - 30, 520), xlim, (ylo, yhi))
    law = (f"a = {cal.a_rad:.4f} rad, b = {cal.b:.4f}" if cal.model is LawModel.LINEAR
           else f"monotone, {len(cal.knots_width_mm) - 1} knots (squares)")
    top.frame("hinge width (mm)", "angle (deg)",
              f"{law}, R^2 = {cal.r2:.4f}, "
              f"scatter {math.degrees(cal.sigma_within_rad):.2f} within / "
              f"{math.degrees(cal.sigma_between_rad):.2f} between runs (deg); band: 95 % fit, dashes: 95 % hinge")
    band = [top.px(x, y) for x, y in zip(ws, fit_deg + np.degrees(q * mean_sd))]
    band += [top.px(x, y) for x, y in zip(ws[::-1], (fit_deg - np.degrees(q * mean_sd))[::-1])]
    d.polygon(band, fill=(255, 220, 200))
    for sgn in (1, -1):
        yy = fit_deg + sgn * np.degrees(q * pred_sd)
        for i in range(0, len(ws) - 1, 4):
            top.polyline(ws[i:i + 3], yy[i:i + 3], (200, 120, 90), 1)
    top.polyline(ws, fit_deg, (214, 39, 40), 2)
    lo, hi = cal.range_width_mm
    for v in (lo, hi):
        top.polyline([v, v], [ylo, yhi], (160, 160, 160), 1)
    for i in range(len(w)):
        colour = RUN_COLOURS[int(p.run[i]) % len(RUN_COLOURS)]
        top.dot(w[i], ang[i], (220, 0, 0) if res.outlier[i] else colour, cross=bool(res.outlier[i]))
    if cal.model is LawModel.MONOTONE:
        for kw_, ka_ in zip(cal.knots_width_mm, np.degrees(cal.knots_angle_rad)):
            if xlim[0] <= kw_ <= xlim[1]:
                X, Y = top.px(kw_, ka_)
                d.rectangle([X - 4, Y - 4, X + 4, Y + 4], outline=(0, 0, 0), width=2)
    for j, run in enumerate(res.runs[:8]):
        d.text((100, 60 + 14 * j), f"o {run}", fill=RUN_COLOURS[j % len(RUN_COLOURS)])
    resid = np.degrees(res.conditional_residual_rad)
    r = max(3.0, float(np.abs(resid).max()) * 1.15)
    bot = _Axes(d, (90, 600, W - 30, 770), xlim, (-r, r))
    bot.frame("hinge width (mm)", "residual (deg)", "residuals from each run's level; x = outlier")
    bot.polyline(xlim, (0, 0), (214, 39, 40), 1)
    for i in range(len(w)):
        colour = RUN_COLOURS[int(p.run[i]) % len(RUN_COLOURS)]
        bot.dot(w[i], resid[i], (220, 0, 0) if res.outlier[i] else colour, r=3, cross=bool(res.outlier[i]))
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    atomic_write(path, buf.getvalue())
