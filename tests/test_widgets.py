"""Tests of irltools.widgets: panels build without a kernel, re-call the function on every
change and show an impossible setting as a message; the rendered book's precomputed frames."""

import base64
import io
import json
import re

import matplotlib

matplotlib.use("Agg")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from irltools.widgets import defaults, fixed, panel, precompute, render, static, tight_image

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


class Recorder:
    """A plotting function that records its calls and refuses slip > 0.5."""

    def __init__(self):
        self.calls = []

    def __call__(self, size=5, slip=0.1, layout="corner", noisy=False, weights=None):
        self.calls.append({"size": size, "slip": slip, "layout": layout, "noisy": noisy})
        if slip > 0.5:
            raise ValueError(f"slip={slip} is too large for this world")
        _, ax = plt.subplots(figsize=(2, 2))
        ax.plot(np.arange(size))
        return ax


CONTROLS = {
    "size": (2, 10, 1),
    "slip": (0.0, 1.0, 0.05),
    "layout": ["corner", "two goals"],
    "noisy": True,
    "weights": np.ones(3),
}


def only_output(p):
    (out,) = p.output.outputs
    assert out["output_type"] == "display_data"
    return out["data"]


def test_defaults_come_from_the_function_signature_and_the_specs():
    f = Recorder()
    start = defaults(f, **CONTROLS)
    assert {k: start[k] for k in ("size", "slip", "layout", "noisy")} == {
        "size": 5,
        "slip": 0.1,
        "layout": "corner",
        "noisy": True,
    }
    np.testing.assert_array_equal(start["weights"], np.ones(3))
    # an explicit value in a 4-tuple wins; an out-of-range function default falls back to min
    assert defaults(f, size=(2, 10, 1, 7))["size"] == 7
    assert defaults(f, size=(6, 10))["size"] == 6
    assert defaults(f, layout=["two goals", "corner"])["layout"] == "corner"
    assert defaults(f, layout={"A": "a", "B": "b"})["layout"] == "a"


def test_panel_builds_without_a_kernel_and_draws_the_default():
    f = Recorder()
    p = panel(f, **CONTROLS)
    assert isinstance(p, widgets.VBox)
    assert set(p.controls) == {"size", "slip", "layout", "noisy"}  # weights is fixed
    assert isinstance(p.controls["size"], widgets.IntSlider)
    assert isinstance(p.controls["slip"], widgets.FloatSlider)
    assert isinstance(p.controls["layout"], widgets.Dropdown)
    assert isinstance(p.controls["noisy"], widgets.Checkbox)
    assert not p.controls["size"].continuous_update
    assert not p.controls["slip"].continuous_update
    assert (p.controls["size"].min, p.controls["size"].max, p.controls["size"].value) == (2, 10, 5)
    assert f.calls == [{"size": 5, "slip": 0.1, "layout": "corner", "noisy": True}]
    data = only_output(p)
    assert base64.b64decode(data["image/png"]).startswith(PNG_MAGIC)
    assert plt.get_fignums() == []  # the panel closed its figure


def test_changing_a_control_recalls_the_function_with_the_new_value():
    f = Recorder()
    p = panel(f, **CONTROLS)
    p.controls["size"].value = 8
    assert f.calls[-1]["size"] == 8
    p.controls["layout"].value = 1  # the dropdown's second option
    assert f.calls[-1] == {"size": 8, "slip": 0.1, "layout": "two goals", "noisy": True}
    p.controls["noisy"].value = False
    assert f.calls[-1]["noisy"] is False
    assert len(f.calls) == 4
    assert "image/png" in only_output(p)


def test_an_impossible_setting_shows_the_message_not_a_traceback():
    f = Recorder()
    p = panel(f, **CONTROLS)
    p.controls["slip"].value = 0.8
    data = only_output(p)
    assert "image/png" not in data
    assert "slip=0.8 is too large for this world" in data["text/plain"]
    assert "slip=0.8 is too large for this world" in data["text/html"]
    assert "Traceback" not in data["text/plain"]
    assert plt.get_fignums() == []
    p.controls["slip"].value = 0.2  # back to a possible setting: a figure again
    assert "image/png" in only_output(p)


def test_other_exceptions_propagate_unless_listed():
    def broken(x=1):
        raise KeyError("bug")

    with pytest.raises(KeyError):
        panel(broken, x=(0, 3))
    p = panel(broken, x=(0, 3), errors=(KeyError,))
    assert "bug" in only_output(p)["text/plain"]


def test_static_draws_the_panels_default_figure():
    f = Recorder()
    fig = static(f, **CONTROLS)
    assert isinstance(fig, Figure)
    assert f.calls == [{"size": 5, "slip": 0.1, "layout": "corner", "noisy": True}]
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), np.arange(5))


def test_widgets_fixed_values_and_functions_returning_a_figure_or_nothing():
    slider = widgets.IntSlider(value=3, min=0, max=9)
    seen = []

    def show(n, pair, label):
        seen.append((n, pair, label))
        plt.figure()  # draws a new figure, returns nothing

    p = panel(show, n=slider, pair=fixed((1, 2)), label=("a", "b"))
    assert p.controls["n"] is slider
    slider.value = 4
    assert seen == [(3, (1, 2), "a"), (4, (1, 2), "a")]
    assert "image/png" in only_output(p)

    out = render(lambda: plt.figure(), {}, (ValueError,))
    assert "image/png" in out["data"]


@pytest.mark.parametrize(
    ("controls", "error", "match"),
    [
        ({"x": (3, 1)}, ValueError, "min < max"),
        ({"x": (0, 1, -0.1)}, ValueError, "step must be positive"),
        ({"x": (0, 1, 0.1, 2.0)}, ValueError, "outside"),
        ({"x": []}, ValueError, "must not be empty"),
    ],
)
def test_bad_control_specs(controls, error, match):
    with pytest.raises(error, match=match):
        panel(lambda x=0: plt.figure(), **controls)


def test_plot_fn_must_be_callable_and_return_a_figure():
    with pytest.raises(TypeError, match="callable"):
        panel(3)
    plt.figure()  # an older figure is not taken for the function's
    with pytest.raises(TypeError, match="must return a Figure or Axes"):
        static(lambda: 3)


# ------------------------------------------------------------ the rendered book's frames
def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _book_data(html: str) -> dict:
    payload = re.search(r"<script type=\"application/json\" data-irl-panel-data>(.*?)</script>",
                        html, re.S).group(1)  # fmt: skip
    return json.loads(payload.replace("<\\/", "</"))


def test_sliders_take_round_values_with_both_ends_and_the_default():
    f = Recorder()
    b = precompute(f, size=(2, 10, 1), slip=(0.0, 1.0, 0.05), layout=["corner", "two goals"])
    size, slip, layout = b.controls
    assert size.values == tuple(range(2, 11)) and size.n_jupyter == 9  # 9 steps ≤ 11: all
    assert size.values[size.default] == 5 and size.labels[0] == "2"
    assert slip.n_jupyter == 21 and len(slip.values) <= 11
    assert slip.values == (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    assert slip.labels[1] == "0.10" and slip.values[slip.default] == 0.1
    assert layout.values == ("corner", "two goals") and layout.n_jupyter is None
    # the default off the round grid is kept, and both ends
    b = precompute(f, size=(1, 200, 1, 37), book_values=6)
    (size,) = b.controls
    assert len(size.values) <= 6 and {1, 37, 200} <= set(size.values)
    assert all(v in (1, 37, 200) or v % 50 == 0 for v in size.values)
    with pytest.raises(ValueError, match="book_values"):
        precompute(f, size=(1, 200, 1), book_values=2)


def test_every_combination_when_few_else_one_control_at_a_time():
    f = Recorder()
    grid = precompute(f, size=(2, 6, 1), layout=["corner", "two goals"], noisy=True)
    assert grid.mode == "grid" and len(grid.settings) == 5 * 2 * 2
    assert grid.settings[0] == (3, 0, 1)  # the default first: size 5, corner, noisy
    assert len(set(grid.settings)) == 20 and len(f.calls) == 20
    assert f.calls[0] == {"size": 5, "slip": 0.1, "layout": "corner", "noisy": True}

    f = Recorder()
    sweep = precompute(f, size=(2, 10, 1), slip=(0.0, 0.5, 0.05), layout=["corner", "two goals"])
    assert sweep.mode == "sweep"  # 9 * 11 * 2 = 198 > 64
    assert len(sweep.settings) == 1 + 8 + 10 + 1
    default = sweep.settings[0]
    for s in sweep.settings:  # each differs from the default in at most one control
        assert sum(a != b for a, b in zip(s, default, strict=True)) <= 1
    assert (0, 0, 1) not in sweep.views  # two controls moved: not precomputed
    assert "Precomputed for the book: each control moved on its own" in sweep.caption
    assert "computed only in Jupyter" in sweep.caption
    assert "Precomputed for the book: every combination" in grid.caption
    # the fixed value reaches the function in every call, with no control
    g = Recorder()
    b = precompute(g, size=(2, 3, 1), weights=fixed((1, 2)))
    assert [c.name for c in b.controls] == ["size"] and len(g.calls) == 2


def test_the_default_frame_is_what_the_plotting_function_draws():
    f = Recorder()
    b = precompute(f, **CONTROLS)
    fig = static(f, **CONTROLS)
    buf = io.BytesIO()
    tight_image(fig).save(buf, format="PNG")  # = savefig(bbox_inches="tight"), tested below
    drawn, frame = _pixels(buf.getvalue()), _pixels(b.frames[b.views[b.settings[0]][1]])
    assert frame.shape == drawn.shape
    assert np.abs(frame - drawn).mean() < 0.5  # the palette PNG is the same picture
    other = _pixels(b.frames[b.views[(5, 1, 0, 1)][1]])  # size 8: a longer line
    # another setting is another picture: some pixels change completely (a mean would depend on
    # how much of the figure the longer line covers)
    assert other.shape != drawn.shape or np.abs(other - drawn).max() > 100
    alt = b.views[b.settings[0]][2]
    assert alt == "Figure for size 5, slip 0.10, layout corner, noisy on"
    assert plt.get_fignums() == [fig.number]  # precompute closed all its figures


def test_an_impossible_setting_gets_the_message_jupyter_shows():
    f = Recorder()
    b = precompute(f, **CONTROLS)
    slip = b.controls[1]
    j = slip.values.index(0.8)
    setting = (b.controls[0].default, j, 0, 1)
    kind, text = b.views[setting]
    assert kind == "message"
    jupyter = render(f, b.kwargs(setting) | {"weights": np.ones(3)}, (ValueError,))
    assert (
        text
        == jupyter["data"]["text/plain"]
        == "⚠ This setting is not possible: " + ("slip=0.8 is too large for this world")
    )
    data = _book_data(b.html)
    assert data["views"][",".join(map(str, setting))] == [text]


def test_identical_frames_are_stored_once_and_the_html_is_deterministic():
    def show(size=3, unused="a"):
        _, ax = plt.subplots(figsize=(2, 2))
        ax.plot(np.arange(size))
        return ax

    b = precompute(show, size=(2, 4, 1), unused=["a", "b", "c"])
    assert len(b.settings) == 9 and len(b.frames) == 3  # `unused` changes nothing
    assert all(png.startswith(PNG_MAGIC) for png in b.frames)
    assert precompute(show, size=(2, 4, 1), unused=["a", "b", "c"]).html == b.html


def test_the_html_panel_has_labelled_native_controls_and_every_view():
    f = Recorder()
    b = precompute(f, **CONTROLS)
    page = b.html
    data = _book_data(page)
    assert set(data["views"]) == {",".join(map(str, s)) for s in b.settings}
    assert len(data["frames"]) == len(b.frames)
    assert all(u.startswith("data:image/png;base64,") for u in data["frames"])
    assert data["labels"][0] == [str(v) for v in range(2, 11)]
    ids = re.findall(r'<label for="([^"]+)">', page)
    assert len(ids) == 4
    for i in ids:
        assert f'id="{i}"' in page
    assert page.count('type="range"') == 2 and page.count("<select") == 1
    assert page.count('type="checkbox"') == 1
    assert 'aria-valuetext="5"' in page and 'value="3"' in page  # size 5 is index 3
    assert "This combination is computed only in Jupyter" in page
    assert 'alt="Figure for size 5, slip 0.10, layout corner, noisy on"' in page


def test_panel_carries_the_book_html_only_when_frames_are_requested(monkeypatch):
    f = Recorder()
    monkeypatch.delenv("IRL_PANEL_FRAMES", raising=False)
    live = panel(f, size=(2, 4, 1))
    assert live.book is None and "text/html" not in live._repr_mimebundle_()
    assert len(f.calls) == 1  # only the live panel's first figure

    monkeypatch.setenv("IRL_PANEL_FRAMES", "1")
    p = panel(f, size=(2, 4, 1))
    bundle = p._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert bundle["text/html"] == p.book.html and 'class="irl-panel"' in bundle["text/html"]
    assert len(p.book.settings) == 3
    p.controls["size"].value = 4  # the live panel still redraws
    assert f.calls[-1]["size"] == 4 and "image/png" in only_output(p)

    monkeypatch.setenv("IRL_PANEL_FRAMES", "0")
    assert panel(f, size=(2, 4, 1)).book is None
    assert panel(f, size=(2, 4, 1), frames=True).book is not None


# ------------------------------------------------------------------ one-draw cropping
def _savefig_tight(fig):
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("RGBA")).astype(int)


@pytest.mark.parametrize("layout", [None, "constrained"])
def test_tight_image_is_the_picture_savefig_tight_makes(layout):
    """One draw, cropped: the same picture as savefig's two draws, within a pixel of margin."""
    fig, axes = plt.subplots(1, 2, figsize=(6, 3), layout=layout)
    for ax in axes:
        ax.imshow(np.random.default_rng(0).random((6, 6)))
        ax.set_title("a title")
        ax.set_xlabel("a label")
    ours = np.asarray(tight_image(fig)).astype(int)
    ref = _savefig_tight(fig)
    plt.close(fig)
    assert abs(ours.shape[0] - ref.shape[0]) <= 2 and abs(ours.shape[1] - ref.shape[1]) <= 2
    # the best alignment (the two crops may start a pixel apart) matches pixel for pixel
    h, w = min(ours.shape[0], ref.shape[0]) - 2, min(ours.shape[1], ref.shape[1]) - 2
    best = min(
        np.abs(ours[i : i + h, j : j + w] - ref[k : k + h, m : m + w]).mean()
        for i in range(3)
        for j in range(3)
        for k in range(3)
        for m in range(3)
    )
    assert best < 3.0  # mean absolute difference of a few levels of 255 (a wrong crop: ~30)
    assert (ours[0, 0] == [255, 255, 255, 255]).all()  # the margin is the white background


def test_tight_image_falls_back_when_an_artist_is_outside_the_canvas():
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 1], label="a line")
    ax.legend(loc="upper left", bbox_to_anchor=(1.3, 1.0))  # well to the right of the figure
    width_px = fig.get_size_inches()[0] * fig.dpi
    ours = np.asarray(tight_image(fig))
    ref = _savefig_tight(fig)
    plt.close(fig)
    assert ours.shape[1] > width_px  # the legend was kept, not cut off at the canvas edge
    assert ours.shape == ref.shape


def _canvas(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def _log_figure(minor: bool = True):
    from irltools.plotting import plot_grid_values

    fig, (ax1, ax2, ax3, ax4) = plt.subplots(1, 4, figsize=(11, 3), layout="constrained")
    x = np.geomspace(64, 65536, 6)
    ax1.loglog(x, x**1.5, "o-", label=r"$x^{1.5}$")  # minor ticks on both axes, unlabelled
    ax1.set(xlabel="states", ylabel="operations")
    ax1.legend()
    ax2.semilogy(np.arange(10), np.geomspace(1e-2, 10, 10))
    ax2.tick_params(which="both", right=True, direction="in")  # marks on both sides
    ax2.set_xticks([0, 3, 9], ["start", "middle", "end"])  # fixed ticks with marks
    ax3.semilogy(np.arange(10), np.geomspace(1, 5, 10))  # under a decade: labelled minor ticks
    plot_grid_values(np.arange(16.0), 4, ax4, title="a grid")  # fixed cell indices
    if not minor:
        for ax in (ax1, ax2, ax3):
            ax.minorticks_off()
    return fig


def test_merged_ticks_draw_the_same_pixels():
    from matplotlib.ticker import NullLocator

    from irltools.widgets import _merge_ticks

    ref = _canvas(_log_figure())
    fig = _log_figure()
    merged = _merge_ticks(fig)
    ax1, ax2, ax3, ax4 = fig.axes[:4]

    def gone(axis, which="minor"):
        locator = axis.get_minor_locator() if which == "minor" else axis.get_major_locator()
        return isinstance(locator, NullLocator)

    assert gone(ax1.xaxis) and gone(ax1.yaxis) and gone(ax2.yaxis)
    assert not gone(ax1.xaxis, "major")  # log decades: matplotlib's own
    assert gone(ax2.xaxis, "major") and gone(ax4.xaxis, "major") and gone(ax4.yaxis, "major")
    assert not gone(ax3.yaxis)  # its minor ticks carry labels: left alone
    np.testing.assert_array_equal(_canvas(fig), ref)
    assert all(m.still_valid() for m in merged)
    fig = _log_figure()
    for m in _merge_ticks(fig):  # undone: matplotlib's ticks again, the same picture
        m.undo()
    assert not gone(fig.axes[0].xaxis) and not gone(fig.axes[3].xaxis, "major")
    np.testing.assert_array_equal(_canvas(fig), ref)
    assert (ref != _canvas(_log_figure(minor=False))).any()  # the minor ticks are drawn


def test_tight_image_of_merged_ticks_is_the_picture_of_matplotlibs_ticks(monkeypatch):
    from irltools import widgets

    fig = _log_figure()
    ours = np.asarray(tight_image(fig))
    assert fig.get_layout_engine().__class__.__name__ == "PlaceHolderLayoutEngine"
    monkeypatch.setattr(widgets, "_merge_ticks", lambda fig: [])  # matplotlib's own ticks
    np.testing.assert_array_equal(ours, np.asarray(tight_image(_log_figure())))


def test_tight_image_undoes_the_merge_when_the_layout_moves_the_ticks(monkeypatch):
    from irltools import widgets

    monkeypatch.setattr(widgets, "_merge_ticks", lambda fig: [])
    ref = np.asarray(tight_image(_log_figure()))
    monkeypatch.undo()
    monkeypatch.setattr(widgets._MergedTicks, "still_valid", lambda self: False)
    fig = _log_figure()
    ours = np.asarray(tight_image(fig))
    assert fig.get_layout_engine().__class__.__name__ == "ConstrainedLayoutEngine"
    assert not [a for ax in fig.axes for a in ax.artists if isinstance(a, widgets._TickArtist)]
    # matplotlib's ticks, laid out a second time (constrained layout moves by a pixel or two)
    assert abs(ours.shape[0] - ref.shape[0]) <= 2 and abs(ours.shape[1] - ref.shape[1]) <= 2


def test_labelled_fixed_ticks_stay_where_matplotlib_places_text_by_them():
    from matplotlib.ticker import NullLocator

    from irltools.widgets import _merge_ticks

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(6, 3), layout="constrained")
    for ax in (ax1, ax2):
        ax.plot([0, 1, 2], [0, 1, 4])
        ax.set_xticks([0, 1, 2], ["a", "b", "c"])
        ax.set_yticks([0, 2, 4])
    ax1.set_xlabel("an axis label, placed below the tick labels")
    ax2.tick_params(labeltop=True)  # the title goes above these
    ax2.set_title("a title")
    _merge_ticks(fig)
    assert not isinstance(ax1.xaxis.get_major_locator(), NullLocator)
    assert not isinstance(ax2.xaxis.get_major_locator(), NullLocator)
    assert isinstance(ax1.yaxis.get_major_locator(), NullLocator)  # no label: merged
