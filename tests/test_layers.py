"""The kit's layering holds: import-linter's contracts (pyproject.toml) and no import cycles.

config <- (world | store) <- learn <- evaluate <- (show | course) <- experiments <- cli; the world
imports no torch; nothing but the CLI imports experiments; no two modules import each other,
directly or around a loop.
"""

import subprocess
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[1]


def test_import_linter_contracts_are_kept():
    lint_imports = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint_imports), "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def import_cycles(package: str) -> list[list[str]]:
    """The strongly connected groups of more than one module in the package's import graph."""
    graph = grimp.build_graph(package, cache_dir=None)
    imports = {module: sorted(graph.find_modules_directly_imported_by(module)) for module in graph.modules}
    order, lowest, on_stack, stack, groups = {}, {}, set(), [], []

    def visit(module: str) -> None:
        # Tarjan's algorithm, with an explicit stack of (module, its next import) to avoid recursion.
        work = [(module, iter(imports[module]))]
        order[module] = lowest[module] = len(order)
        stack.append(module)
        on_stack.add(module)
        while work:
            current, pending = work[-1]
            for imported in pending:
                if imported not in order:
                    order[imported] = lowest[imported] = len(order)
                    stack.append(imported)
                    on_stack.add(imported)
                    work.append((imported, iter(imports[imported])))
                    break
                if imported in on_stack:
                    lowest[current] = min(lowest[current], order[imported])
            else:
                work.pop()
                if work:
                    lowest[work[-1][0]] = min(lowest[work[-1][0]], lowest[current])
                if lowest[current] == order[current]:
                    group = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        group.append(member)
                        if member == current:
                            break
                    if len(group) > 1:
                        groups.append(sorted(group))

    for module in sorted(imports):
        if module not in order:
            visit(module)
    return groups


def test_no_import_cycle_among_explore_kit_modules():
    assert import_cycles("explore_kit") == []
