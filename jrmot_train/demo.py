"""The README's main job: generate the sample set, train, export, track, evaluate, print results."""

from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="jrmot-demo", description=__doc__)
    parser.parse_args(argv)
    print("jrmot-demo: the pipeline stages land with the readers, the generator and the models.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
