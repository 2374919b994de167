"""Developer tools: measurements of the code, not results of the model (no run folders).

:mod:`~membrane_cli.devtools.benchmark`   ``membrane benchmark``: the work-precision study of the
                                          core against the thesis's shooting baseline (scenes and
                                          points: ``benchmark_points``, references:
                                          ``benchmark_refs``)
:mod:`~membrane_cli.devtools.stress`      the stress matrix's cases, pass rules and report
                                          (``benchmarks/stress_matrix.py``, ``tests/test_stress.py``)
"""
