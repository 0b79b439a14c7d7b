"""`granpois run` with clock stamps: `python -m bench.first_event STAMPS.json granpois-run-args...`.

Runs the real command line (granpois.cli.main) in this process, with the engine's `advance` and
`Run.create` wrapped to note when they first return, and writes the stamps (time.monotonic, which
is system-wide, so the parent can subtract its own spawn time) to STAMPS.json. Wrapping changes
no work: the wrappers only read the clock.
"""

import time

STARTED = time.monotonic()  # before any granpois or numba import

import json  # noqa: E402
import sys  # noqa: E402


def main() -> None:
    out, argv = sys.argv[1], sys.argv[2:]
    stamps = {"interpreter_up": STARTED}
    from granpois import cli, simulation
    from granpois.engine import loop  # `run` imports these anyway (lazily, inside the command)

    stamps["imported"] = time.monotonic()
    real_advance, real_create = loop.advance, simulation.Run.create.__func__

    def advance(*args):
        result = real_advance(*args)
        stamps.setdefault("first_events", time.monotonic())
        return result

    def create(cls, *args, **kwargs):
        run = real_create(cls, *args, **kwargs)
        stamps["created"] = time.monotonic()
        return run

    loop.advance, simulation.Run.create = advance, classmethod(create)
    try:
        cli.main(argv, standalone_mode=False)
    finally:
        stamps["exited"] = time.monotonic()
        with open(out, "w") as f:
            json.dump(stamps, f)


if __name__ == "__main__":
    main()
