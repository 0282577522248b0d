"""The `figures` verb: the paper's Figures 4, 5 and 6 as PNG files.

    lugre-tire figures --out DIR

Guide: doc/model.md (the paper's figures).
"""

HELP = "regenerate the paper's Figures 4, 5 and 6 as PNG"


def add_arguments(parser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")


def run(args) -> int:
    from ..api.figures import make_figures

    for path in make_figures(args.out):
        print(path)
    return 0
