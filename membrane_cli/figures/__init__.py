"""Figures, drawn from a run folder's CSV tables only (the tables are the source of truth).

====================  ========================================================================
style                 the shared pyplot set-up (Agg backend, imported lazily) and saving
indent                ``membrane indent``: one figure per thesis figure against d/(2 r0), cases
                      overlaid, events marked: 4.2-4.12 (volume-controlled) or 4.2-4.10 with
                      4.13-4.15 (constant pressure); deformed shapes at the profile
                      displacements with indenter and support to scale
closed_forms          Fig. 2.8 (penetration energy), Fig. 4.16 (critical inflation) and the
                      inflation pressure
failure_map           Figs. 4.17-4.20 and the two E_p formulas compared
====================  ========================================================================

matplotlib is imported inside the functions, so importing these modules is free and no display
is needed.  Axis labels use the thesis's symbols (mathtext); file names carry the thesis's figure
numbers (``fig4_06_lambda_0.png`` is Fig. 4.6).
"""
