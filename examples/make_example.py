"""Write ``examples/indentation_curve.csv``, the README's worked example of ``membrane fit``.

A vesicle-like membrane of inflated radius A = 10 um pressed by a colloidal probe of radius
a = 2 um: the core at G = 0.05 N/m, J0 = 10, r0 = 1.25 (so R = 8 um and rho = a/R = 0.25),
volume-controlled, as exact states at 30 indentations d = 1/3, 2/3, ..., 10 um (d/(2 r0 R) up to
0.5; the model fails locally at 0.550, d = 11.0 um), with 1% multiplicative noise from
numpy.random.default_rng(15).  Run from a checkout: ``.venv/bin/python examples/make_example.py``.
"""

from pathlib import Path

import numpy as np

from membrane_cli import fitting

G, J0, r0, A_um, a_um = 0.05, 10.0, 1.25, 10.0, 2.0
N, SEED, NOISE = 30, 15, 0.01


def main() -> None:
    d_um = np.linspace(10.0 / N, 10.0, N)
    rho = a_um * r0 / A_um
    F_bar = fitting.synthetic_curve(d_um / (2 * A_um), J0=J0, r0=r0, rho=rho, tol=1e-8)
    F_nN = G * A_um * 1e-6 * F_bar * 1e9
    F_nN *= 1 + NOISE * np.random.default_rng(SEED).standard_normal(N)
    out = Path(__file__).with_name("indentation_curve.csv")
    with open(out, "w") as fh:
        fh.write("# made by examples/make_example.py: the membrane core at G = 0.05 N/m, J0 = 10,\n"
                 "# r0 = 1.25 (R = 8 um), indenter radius 2 um, inflated radius 10 um, volume-\n"
                 "# controlled; exact states at tol 1e-8 with 1% noise (numpy default_rng(15)).\n"
                 "# columns: d indentation (um), F force (nN), time (s, ignored by the fit)\n")
        fh.write("d,F,time\n")
        for i, (d, F) in enumerate(zip(d_um, F_nN)):
            fh.write(f"{d:.6g},{F:.6g},{0.1 * i:.1f}\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
