"""Draw the learning curves: success rate on the sparse task per scheme, mean ± std over seeds
(paper Figure 'Success Rate in GridWorld Environments').

    python -m stages.plot --params params.yaml --curves metrics/umaze/curves \\
        --figure metrics/umaze/figures/learning_curves.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcrl import cli
from pcrl.config import Params
from pcrl.plotting import plot_learning_curves
from pcrl.summary import read_curve


def plot(args: argparse.Namespace, params: Params) -> None:
    curves = {}
    for scheme in params.active.ppo.schemes:
        c = read_curve(Path(args.curves) / f"{scheme}.tsv")
        curves[scheme] = (c["timesteps"], c["success_rate"], c["success_std"])
    n = len(params.seeds)
    plot_learning_curves(
        curves,
        f"{params.env}: success on the sparse task ({n} seed{'s' * (n > 1)}, ±1 std)",
        "success rate",
        args.figure,
    )


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--curves", required=True, help="folder of mean curves from the aggregate stage")
    p.add_argument("--figure", required=True, help="output: learning curves (PNG)")
    cli.run(plot, p.parse_args())


if __name__ == "__main__":
    main()
