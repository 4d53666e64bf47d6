"""Make a DAgger chain again (default: the one behind the shipped STEP-lite weights), each step checked against its record.

The chain file (``recipes/chains/step-lite.yaml``) lists the rounds and trainings in order, each
by its record folder under ``results/``; every step runs its frozen recipe with ``step-data`` or
``step-train`` and is then compared with the record (``step_plugins.lite.chain``): a round by its
manifest's counts, a training by its weights' SHA-256. The next round's recipe names its
driver's recorded hash, so a training that came out different stops the chain there.

    bash scripts/setup.sh
    .venv/bin/python scripts/lite_chain.py            # the whole chain: about 2 h 15 min on 2 cores
    .venv/bin/python scripts/lite_chain.py --check    # only say where each step stands, run nothing

Run again after an interruption: steps that match their record are skipped, a round cut off part
way continues. ``--go-on`` carries on past a training that differs (its real hash drives the
next round); the chain then no longer reproduces bit for bit, and the last line says so.
Exit 0 when every step matches its record (and the shipped file is the last training's weights),
1 when one differs, 2 for a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from step_framework.cli import run_command
from step_framework.errors import UserError
from step_plugins.data import cli as data_cli
from step_plugins.learning import train_cli
from step_plugins.lite.chain import State, Step, check_dataset, command, load_chain, recorded_sha256, ships, status
from step_plugins.lite.weights import sha256

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("chain", nargs="?", default=str(ROOT / "recipes" / "chains" / "step-lite.yaml"))
    parser.add_argument("--check", action="store_true", help="report each step against its record; run nothing")
    parser.add_argument("--go-on", action="store_true", help="carry on past a training whose weights differ")
    parser.add_argument("--root", default=str(ROOT), help="where the chain file's records are (the outputs land where the recipes say, "
                                                       "relative paths in the working folder)")
    args = parser.parse_args(argv)
    return run_command(lambda: _run(args), sys.stderr)


def _run(args: argparse.Namespace) -> int:
    root = Path(args.root)
    steps = load_chain(args.chain, root)
    replaced: dict[Path, str] = {}  # a driver retrained differently (with --go-on) -> its real hash
    differs = False
    for step in steps:
        now = status(step)
        if now.state in (State.NOT_MADE, State.PARTIAL) and not args.check:
            _make(steps, step, now.state, replaced.get(step.driver) if step.driver else None)
            now = status(step)
            if now.state in (State.NOT_MADE, State.PARTIAL):
                raise UserError(f"{step.name}: the step ran but left no finished output in {step.out}")
        _say(step, now.state.value, now.detail)
        if now.sha256 is not None and now.sha256 != recorded_sha256(step):
            replaced[step.out / "model.safetensors"] = now.sha256  # its real hash drives the next round
        if now.state is State.DIFFERS:
            differs = True
            if not args.go_on:
                _say(step, "stop", "it is not its record's; --go-on carries on with it")
                return 1
    shipped = ships(args.chain)
    last = [s for s in steps if s.kind == "train"][-1]
    if shipped and status(last).state is State.DONE:
        same = sha256(root / shipped) == sha256(last.out / "model.safetensors")  # the shipped file is the root's
        _say(last, "ships" if same else "differs", f"{shipped} is {'' if same else 'NOT '}this training's weights")
        differs |= not same
    if args.check and any(status(s).state in (State.NOT_MADE, State.PARTIAL) for s in steps):
        sys.stdout.write("not finished: run without --check to make the steps left\n")
        return 1
    sys.stdout.write("the chain does NOT reproduce its records\n" if differs else "the chain reproduces its records\n")
    return 1 if differs else 0


def _make(steps: list[Step], step: Step, state: State, driver_sha256: str | None) -> None:
    argv = command(step, state, driver_sha256)
    _say(step, "run", " ".join(("step-data" if step.kind == "data" else "step-train", *argv)))
    if step.kind == "train":
        check_dataset(steps, step)
        code = train_cli.main(argv)
    else:
        code = data_cli.main(argv)
    if code != 0:
        raise UserError(f"{step.name}: the step exited {code}", hint="see its output above; run again to resume")


def _say(step: Step, what: str, detail: str) -> None:
    sys.stdout.write(f"[{step.index + 1:2d}] {step.kind:5s} {step.name:28s} {what:8s} {detail}\n")
    sys.stdout.flush()


if __name__ == "__main__":
    sys.exit(main())
