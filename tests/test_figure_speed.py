"""The mechanics that make figures cheap change no figure: apfcli/figures/canvas.py encodes
PNGs itself (the same pixels and metadata as matplotlib's savefig through Pillow)."""
from __future__ import annotations

import io
import os

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from apfcli.figures import canvas, style


def _figure():
    fig = canvas.new_figure(4.0, 2.5, left=0.15, bottom=0.2, top=0.8)
    ax = fig.add_subplot()
    x = np.linspace(0, 6, 300)
    ax.plot(x, np.sin(x), label="sin")
    ax.imshow(np.arange(12.0).reshape(3, 4), extent=(4, 6, -1, 0), cmap="magma", alpha=0.7)
    ax.fill_between(x, -0.2, 0.2, alpha=0.15)
    style.heading(fig, "A title", "a caption · ünïcode Φ κ")
    return fig


@pytest.mark.parametrize("dpi", [72, 200, 333])
def test_our_png_is_matplotlibs_png(dpi):
    fig = _figure()
    theirs = io.BytesIO()
    FigureCanvasAgg(fig)
    with style.style():  # as figure_bytes renders
        fig.savefig(theirs, format="png", dpi=dpi, pil_kwargs={"compress_level": 1})
    style.OUTPUT.dpi, old = dpi, style.OUTPUT.dpi
    try:
        ours = canvas.figure_bytes(fig, "png")
    finally:
        style.OUTPUT.dpi = old
    a, b = Image.open(io.BytesIO(theirs.getvalue())), Image.open(io.BytesIO(ours))
    assert (a.mode, a.size) == (b.mode, b.size) == ("RGBA", a.size)
    assert np.array_equal(np.asarray(a), np.asarray(b))  # every pixel
    assert a.info == b.info and "Software" in b.info and b.info["dpi"] == a.info["dpi"]
    # the same compression, filtered otherwise: files of about the same size
    assert 0.7 < len(ours) / len(theirs.getvalue()) < 1.3


def test_what_our_encoder_does_not_write_is_matplotlibs():
    fig = Figure(figsize=(1, 1))
    canvas._Canvas(fig)
    out = io.BytesIO()
    fig.savefig(out, format="png", metadata={"Title": "κ sweep"}, pil_kwargs={"optimize": True})
    im = Image.open(io.BytesIO(out.getvalue()))
    assert im.info["Title"] == "κ sweep" and im.size == (100, 100)


def test_encode_png_round_trips_any_image():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, size=(37, 53, 4), dtype=np.uint8)
    back = Image.open(io.BytesIO(canvas.encode_png(img, 123.0, {"Software": "x"})))
    assert np.array_equal(np.asarray(back), img)
    assert back.info["Software"] == "x" and round(back.info["dpi"][0]) == 123


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork() here")
def test_a_forked_child_draws_with_fonts_of_its_own():
    """The run figures' helper (and every other fork) must not draw mathtext with its parent's
    FT2Font objects: parent and child would read the font files through one shared file
    offset, which corrupts glyphs at random (FreeType's "too many hints"). The parse cache
    that holds them is empty in a child (canvas.py's at-fork hook)."""
    from matplotlib.mathtext import MathTextParser

    fig = canvas.new_figure(2.0, 1.0)
    fig.text(0.1, 0.5, r"$Q_{k+1}$, $\tau$ = 5")
    canvas.figure_bytes(fig, "png")
    assert MathTextParser._parse_cached.cache_info().currsize > 0
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: report its cache, leave without exit handlers
        os.close(r)
        os.write(w, str(MathTextParser._parse_cached.cache_info().currsize).encode())
        os._exit(0)
    os.close(w)
    with os.fdopen(r) as pipe:
        child = int(pipe.read())
    os.waitpid(pid, 0)
    assert child == 0
