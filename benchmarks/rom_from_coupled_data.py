"""The amplitude study of the paper's section IV.A and the aeroelastic ROM of IV.B on coupled
full-order data (issue 9; the numbers and figures are in docs/rom.md).

Reads the histories of benchmarks/make_coupled_data.py (COARSE-mesh data, see docs/rom.md):

* ``chirp_V0{150,250,450}_coarse.h5``: training (the structure-based ROM per amplitude: POD
  mode counts and energies, Fig. 2b; Cl / Phi, Fig. 3; St and xi, Table 1), and at 250 V the
  aeroelastic ROM (linear and nonlinear);
* ``harmonic_V250_St008_coarse.h5`` (Fig. 5) and ``harmonic_V250_St008_half_coarse.h5``
  (Fig. 6, half-chord electrode): held out, the ROMs against the full-order Cl.

    python benchmarks/rom_from_coupled_data.py [--data /work/shared-data] [--out DIR]

Files that are missing are skipped. ``DEWING_QUICK=1`` (or ``--quick``): a coarse frequency
grid and no figures (the test suite runs it on short files).
"""

from __future__ import annotations

import argparse
import json
import os

from dewing.reproduce.rom_study import (FIG5, FIG6, PAPER_AMPLITUDE, PAPER_TABLE1,  # noqa: F401
                                        TRAINING, empirical_response, load, markdown, study)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="/work/shared-data")
    ap.add_argument("--out", default=None, help="where the JSON and figures go (default --data)")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    quick = a.quick or os.environ.get("DEWING_QUICK") == "1"
    res = study(a.data, a.out or a.data, quick=quick)
    print(markdown(res))
    print(json.dumps({"files": res.get("files"), "wall_seconds": res["wall_seconds"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
