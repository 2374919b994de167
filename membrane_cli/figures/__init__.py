"""Figures, drawn from a run folder's CSV tables only (the tables are the source of truth).

====================  ========================================================================
style                 what every figure shares: pyplot (Agg backend, imported lazily), saving,
                      the run's figure options (``figure_size``, ``font_size``, ``style``) and
                      one look (legend style, parameter titles, thresholds, footnotes)
paths                 quantities along the indentation path against d/(2 r0) into a given Axes
                      (the CLI's figures and ``IndentResult.plot``): PCHIP through the
                      computed states, event markers under the chosen E_p formula
shapes                the deformed membrane to scale, coloured by J/J0, into a given Axes
                      (the CLI's ``shapes_<case>`` and ``IndentResult.plot_shape``)
indent                ``membrane indent``: 4.2-4.12 (volume-controlled) or 4.2-4.7, 4.9, 4.10,
                      4.13-4.15 (constant pressure), cases overlaid, and the shapes
closed_forms          Fig. 2.8 (penetration energy), Fig. 4.16 (critical inflation) and the
                      inflation pressure
failure_map           Figs. 4.17-4.20 and the two E_p formulas compared
workers               the mechanism, not the figures: worker processes that import matplotlib
                      while ``membrane indent`` solves, then draw its figures on both cores
====================  ========================================================================

matplotlib is imported inside the functions, so importing these modules is free and no display
is needed.  Axis labels use the thesis's symbols (mathtext) with the scaling in words; titles and
legends use Unicode symbols (cheaper to draw); file names carry the thesis's figure numbers
(``fig4_06_lambda_0.png`` is Fig. 4.6).
"""
