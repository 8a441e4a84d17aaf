#!/usr/bin/env python3
"""Mutate the core one change at a time and check that a test catches each mutation.

    .venv/bin/python scripts/mutations.py            # every mutation
    .venv/bin/python scripts/mutations.py --list     # what each mutates, and the tests it runs
    .venv/bin/python scripts/mutations.py -k leak    # the mutations whose name contains "leak"

A mutation names its target by a function (its qualified name in a file, such as
``SwitchingDelta._step_one`` or ``rk4.step``) and a Python pattern inside it: an expression or
a statement, matched on the syntax tree, so that formatting, comments and edits elsewhere in the
function leave the target found. Every match inside that function is replaced by the mutant's
source text. A function or a pattern that is not found stops the script with exit code 2 and
says which: a target that moved must be updated here, never skipped.

The tests a mutation runs are the ones written to catch it (``pytest -x``, so the first failure
ends its run). The file is restored after its tests ran, whatever happens. A mutation that no
test catches is printed as SURVIVED and makes the exit code 1.
"""

from __future__ import annotations

import argparse
import ast
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """One change of the core and the tests that must catch it.

    Attributes
    ----------
    what : str
        What the mutation does, as the report prints it.
    path : str
        The file, relative to the repository's root.
    function : str
        Qualified name of the function the pattern is looked for in (``Class.method``,
        ``outer.inner``).
    pattern : str
        A Python expression or statement; every node of the function equal to it (on the
        syntax tree) is replaced.
    mutant : str
        The source text that replaces each match.
    tests : tuple of str
        pytest node ids or files that must fail on the mutant.
    """

    what: str
    path: str
    function: str
    pattern: str
    mutant: str
    tests: tuple[str, ...]


T_ENGINE, T_SIM, T_CTRL = (
    "tests/test_engine.py",
    "tests/test_simulator.py",
    "tests/test_controllers.py",
)
T_CLASSIC, T_METRICS = "tests/test_classic_learning.py", "tests/test_metrics.py"
T_GUARD = "tests/test_guard.py"

MUTATIONS = [
    Mutation(
        "learning law: one run's rank-1 step scaled by 0.9",
        "framework/controllers/law.py",
        "SwitchingDelta._step_one",
        "_dger(1.0, S, ge2, a=W, overwrite_a=True)",
        "_dger(0.9, S, ge2, a=W, overwrite_a=True)",
        (T_CTRL, T_ENGINE),
    ),
    Mutation(
        "learning law: the stacked step scaled by 0.9",
        "framework/controllers/law.py",
        "SwitchingDelta._step_stacked",
        "W += ge2[:, :, None] * S[:, None, :]",
        "W += 0.9 * ge2[:, :, None] * S[:, None, :]",
        (T_ENGINE,),
    ),
    Mutation(
        "leakage: its sign flipped in one run's law",
        "framework/controllers/law.py",
        "SwitchingDelta._step_one",
        "W -= self.leak * on * W",
        "W += self.leak * on * W",
        (T_ENGINE, T_CTRL),
    ),
    Mutation(
        "leakage: its sign flipped in the stacked law",
        "framework/controllers/law.py",
        "SwitchingDelta._step_stacked",
        "W -= (self.leak * on)[:, :, None] * W",
        "W += (self.leak * on)[:, :, None] * W",
        (T_ENGINE,),
    ),
    Mutation(
        "switching threshold: a column switches while its norm is below W0",
        "framework/controllers/law.py",
        "SwitchingDelta._step_one",
        "np.einsum('ij,ij->j', W, W) >= self.w0sq",
        "np.einsum('ij,ij->j', W, W) < self.w0sq",
        (T_ENGINE, T_CTRL),
    ),
    Mutation(
        "RK4 weights: (1, 2, 2, 1) / 6 -> (2, 2, 2, 0) / 6 on the velocity",
        "framework/engine/integrators.py",
        "rk4.step",
        "v + h6 * (a1 + a4 + s23 + s23)",
        "v + h6 * (a1 + a1 + s23 + s23)",
        (T_SIM,),
    ),
    Mutation(
        "hold interval: MBFF-avg's and the capacity check's reference at the tick",
        "trajectories/sampling.py",
        "hold_averaged_torques",
        "traj.evaluate(t + xi * dt)",
        "traj.evaluate(t + 0.0 * xi * dt)",
        (T_ENGINE,),
    ),
    Mutation(
        "PD law: K1 halved in the composite error e2 (one run and batched)",
        "framework/controllers/law.py",
        "pd_feedback",
        "de + K1 * e",
        "de + 0.5 * K1 * e",
        (T_CTRL,),
    ),
    Mutation(
        "PD law: the integral term's update halved (one run and batched)",
        "framework/controllers/law.py",
        "integral_step",
        "integral += dt * e2",
        "integral += 0.5 * dt * e2",
        (T_CTRL, T_ENGINE),
    ),
    Mutation(
        "batched kernel: the integral term's sign flipped",
        "framework/engine/kernels.py",
        "PDFamily._step",
        "ff + integral_step(self.I, e2, self.KI, self.dtI)",
        "ff - integral_step(self.I, e2, self.KI, self.dtI)",
        (T_ENGINE,),
    ),
    Mutation(
        "batched kernel: a network group's feedforward halved",
        "framework/engine/kernels.py",
        "_NetGroup.step",
        "ff_all[self.idx] += ffn",
        "ff_all[self.idx] += 0.5 * ffn",
        (T_ENGINE,),
    ),
    Mutation(
        "Slotine-Li: the adaptation's sign flipped",
        "framework/controllers/slotine_li.py",
        "SlotineLi.step",
        "self.theta_ += step",
        "self.theta_ -= step",
        (T_CLASSIC,),
    ),
    Mutation(
        "ILC: the update's sign flipped",
        "framework/controllers/ilc.py",
        "ILC._learn",
        "self.table_ + self.gain * sampled",
        "self.table_ - self.gain * sampled",
        (T_CLASSIC,),
    ),
    Mutation(
        "torque saturation: clipped at twice the limit",
        "framework/engine/loop.py",
        "execute",
        "np.minimum(np.maximum(tau, nlim), lim)",
        "np.minimum(np.maximum(tau, 2 * nlim), 2 * lim)",
        (f"{T_SIM}::test_the_plant_receives_the_limit_after_a_command_far_beyond_it",),
    ),
    Mutation(
        "MATE: the mean absolute error instead of the maximum",
        "framework/metrics.py",
        "mate",
        "np.abs(e).max(axis=0)",
        "np.abs(e).mean(axis=0)",
        (T_METRICS,),
    ),
    Mutation(
        "learning guard: the learning corner left at K1 on a rise",
        "framework/controllers/guard.py",
        "LearningGuard._act",
        "lam[i] = self.floor[i]",
        "lam[i] = lam[i]",
        (f"{T_GUARD}::test_the_guard_acts_on_a_rise_and_climbs_its_ladder",),
    ),
    Mutation(
        "learning guard: the engine never feeds it",
        "framework/engine/loop.py",
        "execute",
        "watched = any(g is not None for g in guards)",
        "watched = False",
        (f"{T_GUARD}::test_without_the_guard_the_unknown_rotor_spins_the_wrist",),
    ),
]


class TargetNotFound(Exception):
    """A mutation's function or pattern is not in its file."""


def _find_function(tree: ast.Module, qualname: str) -> ast.AST:
    scope: ast.AST = tree
    for part in qualname.split("."):
        kids = [
            node
            for node in ast.walk(scope)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            and node.name == part
            and node is not scope
        ]
        if not kids:
            raise TargetNotFound(f"no function or class {part!r} (of {qualname!r})")
        scope = min(kids, key=lambda node: node.lineno)  # the outermost of that name
    return scope


def _pattern_node(pattern: str) -> ast.AST:
    body = ast.parse(pattern).body
    if len(body) != 1:
        raise TargetNotFound(f"the pattern {pattern!r} is not one expression or statement")
    node = body[0]
    return node.value if isinstance(node, ast.Expr) else node


def mutate_source(source: str, mutation: Mutation) -> tuple[str, int]:
    """The source with every match of the mutation's pattern replaced, and the match count.

    Raises
    ------
    TargetNotFound
        The function, or the pattern inside it, is not there.
    """
    function = _find_function(ast.parse(source), mutation.function)
    want = ast.dump(_pattern_node(mutation.pattern))
    matches = [
        node
        for node in ast.walk(function)
        if hasattr(node, "end_col_offset") and ast.dump(node) == want
    ]
    if not matches:
        raise TargetNotFound(f"{mutation.pattern!r} is not in {mutation.function}")
    lines = source.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))

    def at(line: int, col: int) -> int:  # ast columns are UTF-8 byte offsets
        return offsets[line - 1] + len(lines[line - 1].encode()[:col].decode())

    out = source
    for node in sorted(matches, key=lambda n: (n.lineno, n.col_offset), reverse=True):
        start, end = at(node.lineno, node.col_offset), at(node.end_lineno, node.end_col_offset)
        out = out[:start] + mutation.mutant + out[end:]
    if ast.dump(ast.parse(out)) == ast.dump(ast.parse(source)):
        raise TargetNotFound(f"the mutant of {mutation.what!r} is the original")
    return out, len(matches)


def run_mutation(mutation: Mutation) -> tuple[list[str], int, float]:
    """Apply one mutation, run its tests, restore the file: (failed tests, matches, seconds)."""
    path = ROOT / mutation.path
    if not path.is_file():
        raise TargetNotFound(f"no file {mutation.path}")
    original = path.read_text()
    mutant, count = mutate_source(original, mutation)
    t0 = time.perf_counter()
    try:
        path.write_text(mutant)
        out = subprocess.run(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *mutation.tests],
            cwd=ROOT,
            capture_output=True,
            text=True,
            stdin=subprocess.DEVNULL,
        ).stdout
    finally:
        path.write_text(original)
    failed = [line.split(" - ")[0][7:] for line in out.splitlines() if line.startswith("FAILED")]
    return failed, count, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-k", default="", help="only the mutations whose name contains this")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTATIONS if args.k in m.what]
    if args.list:
        for m in chosen:
            print(f"{m.what}\n    {m.path}:{m.function}: {m.pattern}  ->  {m.mutant}")
            print(f"    tests: {' '.join(m.tests)}")
        return 0
    for m in chosen:  # every target is checked before any test runs
        try:
            mutate_source((ROOT / m.path).read_text(), m)
        except (TargetNotFound, OSError, SyntaxError) as exc:
            print(f"mutations: {m.what}: target not found: {exc}; update {Path(__file__).name}")
            return 2
    survived = 0
    t0 = time.perf_counter()
    for m in chosen:
        failed, count, seconds = run_mutation(m)
        where = f"{count} site{'s' if count > 1 else ''}, {seconds:.0f} s"
        print(f"{m.what} ({where}): " + (f"caught by {failed[0]}" if failed else "SURVIVED"))
        survived += not failed
        sys.stdout.flush()
    caught = len(chosen) - survived
    print(f"mutations: {caught} of {len(chosen)} caught in {time.perf_counter() - t0:.0f} s")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
