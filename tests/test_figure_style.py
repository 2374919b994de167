"""The figures' shared mathtext parser (figures/style.py) hands each Agg renderer a parser of its
own output type: matplotlib 3.11's renderer parses to paths, 3.7-3.10's to raster images, and a
parser of the other type broke every figure under matplotlib 3.10."""

from __future__ import annotations

import pytest

from membrane_cli.figures import style


@pytest.fixture
def sharing():
    style.pyplot()  # installs the shared parser on RendererAgg
    shared = style._SharedMathText
    kept = dict(shared.parsers)
    shared.parsers.clear()  # parsers of other tests' figures are not this test's
    shared.active = True
    try:
        yield
    finally:
        shared.active = False
        shared.parsers.clear()
        shared.parsers.update(kept)


@pytest.mark.parametrize("output", ["agg", "path"])
def test_a_renderer_gets_a_parser_of_its_own_output_type(sharing, output):
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    renderers = [RendererAgg(100, 100, 100) for _ in range(2)]
    for r in renderers:
        r.mathtext_parser = MathTextParser(output)  # as matplotlib's own __init__ sets it
        assert r.__dict__["_own_mathtext_parser"]._output_type == MathTextParser(output)._output_type
    first, second = (r.mathtext_parser for r in renderers)
    assert first is second  # one parser, one cache, for every figure
    assert first._output_type == MathTextParser(output)._output_type
    parsed = first.parse(r"$d/(2r_0)$", dpi=100, prop=FontProperties(size=10))
    assert parsed.width > 0


def test_outside_save_each_renderer_keeps_its_own(sharing):
    from matplotlib.backends.backend_agg import RendererAgg

    style._SharedMathText.active = False
    a, b = RendererAgg(50, 50, 100), RendererAgg(50, 50, 100)
    assert a.mathtext_parser is not b.mathtext_parser
