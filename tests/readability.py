"""Readability checks of a drawn matplotlib figure (shared by test_plots and test_reproduce).

What "readable at the report's width" means here (pusupu.report.plots states the numbers):
the figure is at most PAGE_MAX_WIDTH_PX pixels wide at its DPI, so the page never shrinks it;
every text is at least MIN_FONT_PT points; no legend lies over an axes that is drawn; no two
texts overlap; no axis label touches another panel (its data area or tick labels); everything
is inside the figure.
"""

from __future__ import annotations

from typing import Any

from pusupu.report.plots import DPI, MIN_FONT_PT, PAGE_MAX_WIDTH_PX

OVERLAP_PX = 1.0  # [px] texts may touch by this much (antialiasing, rounding)


def _drawn_texts(fig: Any, renderer: Any) -> list[Any]:
    """The texts a draw of ``fig`` actually renders (not the spare ticks' stale labels)."""
    from matplotlib.text import Text

    drawn: list[Any] = []
    original = Text.draw

    def record(self: Any, rend: Any) -> None:
        if self.get_visible() and self.get_text().strip():
            drawn.append(self)
        original(self, rend)

    Text.draw = record  # type: ignore[method-assign]
    try:
        fig.draw(renderer)
    finally:
        Text.draw = original  # type: ignore[method-assign]
    return drawn


def _legends(fig: Any) -> list[Any]:
    legends = list(fig.legends)
    legends += [ax.get_legend() for ax in fig.get_axes() if ax.get_legend() is not None]
    return legends


def readability_problems(fig: Any, name: str) -> list[str]:
    """Everything that makes ``fig`` hard to read at the report's width (empty: none)."""
    from matplotlib.transforms import Bbox

    renderer = fig.canvas.get_renderer()
    drawn = _drawn_texts(fig, renderer)
    problems = []
    width_px = fig.get_figwidth() * DPI
    if width_px > PAGE_MAX_WIDTH_PX + 0.5:
        problems.append(f"{name}: {width_px:.0f} px wide at {DPI} dpi > the page's "
                        f"{PAGE_MAX_WIDTH_PX} px (the browser would shrink its text)")
    page = Bbox.from_bounds(0, 0, fig.bbox.width, fig.bbox.height).expanded(1.001, 1.001)
    texts = []
    for t in drawn:
        if t.get_fontsize() < MIN_FONT_PT - 1e-9:
            problems.append(f"{name}: text {t.get_text()!r} at {t.get_fontsize():.1f} pt < "
                            f"{MIN_FONT_PT} pt")
        box = t.get_window_extent(renderer)
        if box.width > 0 and box.height > 0:
            texts.append((t, box))
            if not (page.containsx(box.x0) and page.containsx(box.x1)
                    and page.containsy(box.y0) and page.containsy(box.y1)):
                problems.append(f"{name}: text {t.get_text()!r} is cut by the figure's edge")
    for i, (a, ba) in enumerate(texts):
        for b, bb in texts[i + 1:]:
            inter = Bbox.intersection(ba, bb)
            if inter is not None and min(inter.width, inter.height) > OVERLAP_PX:
                problems.append(f"{name}: texts {a.get_text()!r} and {b.get_text()!r} overlap")
    drawn_axes = [ax for ax in fig.get_axes() if ax.get_visible() and ax.axison]
    for leg in _legends(fig):
        lb = leg.get_window_extent(renderer)
        for ax in drawn_axes:
            inter = Bbox.intersection(lb, ax.get_window_extent(renderer))
            if inter is not None and min(inter.width, inter.height) > OVERLAP_PX:
                title = ax.get_title() or ax.get_ylabel() or "an axes"
                problems.append(f"{name}: a legend lies over the axes {title!r}")
    return problems + neighbour_problems(fig, name)


TOUCH_PX = 2.0  # [px] an axis label this close to another panel's artists reads as touching it


def _panel_boxes(ax: Any, renderer: Any, drawn: list[Any]) -> list[Any]:
    """Boxes of what ``ax`` draws: its data area and its drawn tick labels."""
    boxes = [ax.get_window_extent(renderer)]
    for axis in (ax.xaxis, ax.yaxis):
        boxes += [t.get_window_extent(renderer) for t in axis.get_ticklabels(which="both")
                  if any(t is d for d in drawn)]
    return [b for b in boxes if b.width > 0 and b.height > 0]


def neighbour_problems(fig: Any, name: str) -> list[str]:
    """Axis labels that touch or overlap another panel's data area or tick labels."""
    from matplotlib.transforms import Bbox

    renderer = fig.canvas.get_renderer()
    drawn = _drawn_texts(fig, renderer)  # also lays the figure out as it is saved
    axes = [ax for ax in fig.get_axes() if ax.get_visible() and ax.axison]
    problems = []
    for a in axes:
        labels = [lab for lab in (a.xaxis.label, a.yaxis.label)
                  if lab.get_visible() and lab.get_text().strip()]
        for lab in labels:
            box = lab.get_window_extent(renderer).expanded(1.0, 1.0).padded(TOUCH_PX)
            for b in axes:
                if b is a:
                    continue
                if any(Bbox.intersection(box, other) is not None
                       for other in _panel_boxes(b, renderer, drawn)):
                    where = b.get_title() or b.get_ylabel() or b.get_xlabel() or "a colour bar"
                    problems.append(f"{name}: the label {lab.get_text()!r} of "
                                    f"{a.get_title() or 'an axes'!r} touches the panel {where!r}")
                    break
    return problems
