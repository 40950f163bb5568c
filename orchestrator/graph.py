"""The dependency graph of a system and the schedules derived from it.

Nodes are the connected inputs and the outputs the master reads. Edges run from an
output to the inputs it feeds (connections) and from an input to the outputs of the
same component that depend on it directly (``<ModelStructure>`` dependencies). A cycle
in this graph is an algebraic loop.

:func:`propagation_schedule` orders "set these inputs" and "get these outputs" batches
so that one pass makes every input consistent with the outputs at a communication
point, with as few FMI calls as the feedthrough allows; strongly connected parts of the
graph (algebraic loops) become :class:`Loop` items that the master solves by iteration. :func:`gauss_seidel_order`
orders components so that those whose states are driven by another's outputs step
after it.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

from .system import System

Node = tuple[str, str, str]  # (component, variable, "in" | "out")


@dataclass(frozen=True)
class Batch:
    """One FMI call's worth of work: set inputs or get outputs of one component."""

    component: str
    kind: str  # "set" or "get"
    variables: tuple[str, ...]


def _graph(system: System) -> tuple[set[Node], dict[Node, list[Node]]]:
    edges: dict[Node, list[Node]] = defaultdict(list)
    nodes: set[Node] = set()
    connected_inputs: dict[str, set[str]] = defaultdict(set)
    for c in system.connections:
        src, dst = (c.source, c.source_var, "out"), (c.target, c.target_var, "in")
        nodes |= {src, dst}
        edges[src].append(dst)
        connected_inputs[c.target].add(c.target_var)
    for comp, var, kind in list(nodes):
        if kind != "out":
            continue
        deps = system.components[comp].model.dependencies.get(var, ())
        for d in deps:
            if d in connected_inputs[comp]:
                edges[(comp, d, "in")].append((comp, var, "out"))
    return nodes, edges


def _strongly_connected(nodes: set[Node], edges: dict[Node, list[Node]]) -> list[list[Node]]:
    """Tarjan's algorithm, iteratively: the strongly connected components."""
    index: dict[Node, int] = {}
    low: dict[Node, int] = {}
    on_stack: set[Node] = set()
    stack: list[Node] = []
    found: list[list[Node]] = []
    counter = 0
    for root in sorted(nodes):
        if root in index:
            continue
        work = [(root, iter(edges.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                scc = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    scc.append(member)
                    if member == node:
                        break
                found.append(sorted(scc))
    return found


@dataclass(frozen=True)
class Loop:
    """An algebraic loop: inputs and outputs that depend on each other without delay.

    Solved by iterating: set ``inputs`` (batches), read ``outputs`` (batches)."""

    inputs: tuple[Batch, ...]
    outputs: tuple[Batch, ...]

    @property
    def components(self) -> list[str]:
        return sorted({b.component for b in self.inputs + self.outputs})

    def describe(self) -> str:
        names = [f"{b.component}.{v}" for b in self.outputs for v in b.variables]
        return ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")


def propagation_schedule(system: System, read: dict[str, set[str]]) -> list[Batch | Loop]:
    """Batches that propagate outputs to inputs in dependency order.

    ``read`` names, per component, outputs to read besides the connected ones (those
    recorded in the results); they join the component's last read, once its inputs are
    all set. Strongly connected parts of the feedthrough graph become :class:`Loop` items.
    """
    nodes, edges = _graph(system)
    sccs = _strongly_connected(nodes, edges)
    group = {n: i for i, scc in enumerate(sccs) for n in scc}
    is_loop = [len(scc) > 1 or scc[0] in edges.get(scc[0], ()) for scc in sccs]
    indegree = [0] * len(sccs)
    succ: dict[int, set[int]] = defaultdict(set)
    for n in nodes:
        for m in edges.get(n, ()):
            a, b = group[n], group[m]
            if a != b and b not in succ[a]:
                succ[a].add(b)
                indegree[b] += 1
    ready = {i for i, d in enumerate(indegree) if d == 0}
    schedule: list[Batch | Loop] = []
    order = list(system.components)

    def finish(done: set[int]) -> None:
        for i in done:
            ready.discard(i)
            for j in succ[i]:
                indegree[j] -= 1
                if indegree[j] == 0:
                    ready.add(j)

    while ready:
        if any(not is_loop[i] for i in ready):
            # Gets first: reading what is ready lets more inputs be set in one batch.
            for kind, tag in (("get", "out"), ("set", "in")):
                for comp in order:
                    batch = sorted(v for i in ready if not is_loop[i] for c, v, k in sccs[i] if c == comp and k == tag)
                    if batch:
                        schedule.append(Batch(comp, kind, tuple(batch)))
                        finish({group[(comp, v, tag)] for v in batch})
        else:
            i = min(ready)
            members = sccs[i]
            ins = tuple(
                Batch(c, "set", tuple(v for cc, v, k in members if cc == c and k == "in"))
                for c in order
                if any(cc == c and k == "in" for cc, _, k in members)
            )
            outs = tuple(
                Batch(c, "get", tuple(v for cc, v, k in members if cc == c and k == "out"))
                for c in order
                if any(cc == c and k == "out" for cc, _, k in members)
            )
            schedule.append(Loop(ins, outs))
            finish({i})
    return _add_reads(schedule, read, system)


def _add_reads(schedule: list[Batch | Loop], read: dict[str, set[str]], system: System) -> list[Batch | Loop]:
    """Put each output in ``read`` into the component's first get batch after the last
    set of the inputs it depends on directly (a new batch at the end when there is none):
    an output of the state alone, or of inputs set early, costs no FMI call of its own."""

    def sets(item: Batch | Loop, comp: str) -> set[str]:
        batches = item.inputs if isinstance(item, Loop) else [item]
        return {v for b in batches if b.component == comp and b.kind == "set" for v in b.variables}

    for comp, variables in read.items():
        dependencies = system.components[comp].model.dependencies
        for var in sorted(variables):
            needs = set(dependencies.get(var, ()))
            ready = max((i for i, b in enumerate(schedule) if needs & sets(b, comp)), default=-1)
            target = next(
                (
                    i
                    for i, b in enumerate(schedule)
                    if i > ready and isinstance(b, Batch) and b.component == comp and b.kind == "get"
                ),
                None,
            )
            if target is None:
                schedule.append(Batch(comp, "get", (var,)))
            else:
                batch = schedule[target]
                assert isinstance(batch, Batch)  # target is a get batch
                if var not in batch.variables:
                    schedule[target] = Batch(comp, "get", tuple(sorted((*batch.variables, var))))
    return schedule


def gauss_seidel_order(system: System) -> list[str]:
    """Components ordered so that a component steps after those whose outputs drive it.

    Edges into inputs that act only through a component's state (no direct feedthrough)
    order the stepping; cycles of such edges are broken in declaration order.
    """
    feedthrough: dict[str, set[str]] = defaultdict(set)
    for name, comp in system.components.items():
        for deps in comp.model.dependencies.values():
            feedthrough[name].update(deps)
    after: dict[str, set[str]] = defaultdict(set)
    for c in system.connections:
        if c.source != c.target and c.target_var not in feedthrough[c.target]:
            after[c.target].add(c.source)
    order: list[str] = []
    placed: set[str] = set()
    pending = list(system.components)
    while pending:
        for name in pending:
            if after[name] <= placed:
                break
        else:
            name = pending[0]  # a cycle: keep the order the user declared
        order.append(name)
        placed.add(name)
        pending.remove(name)
    return order
