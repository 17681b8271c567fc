"""The dependency order of a system's components, one definition for every loop that steps them:
the co-simulation master (ftmanip.master) and the in-process loop (ftmanip.systems.loop)."""

from __future__ import annotations

__all__ = ["dependency_order"]


def dependency_order(names, edges) -> tuple[list, list]:
    """Kahn's algorithm, stable in the order of ``names``.

    Parameters
    ----------
    names : sequence of str
        The components, in declaration order.
    edges : iterable of (str, str)
        (source, destination): the destination reads an output of the source through direct
        feedthrough, so the source must come first.  Self-loops and repeats are ignored.

    Returns
    -------
    (order, left) : (list, list)
        The components in dependency order, and those left on an algebraic loop (in ``names``
        order; empty when there is none).
    """
    names = list(names)
    pos = {n: i for i, n in enumerate(names)}
    succ = {n: set() for n in names}
    indeg = dict.fromkeys(names, 0)
    for a, b in edges:
        if a != b and b not in succ[a]:
            succ[a].add(b)
            indeg[b] += 1
    order = []
    ready = [n for n in names if indeg[n] == 0]
    while ready:
        n = ready.pop(0)
        order.append(n)
        for m in sorted(succ[n], key=pos.__getitem__):
            indeg[m] -= 1
            if indeg[m] == 0:
                ready.append(m)
    return order, [n for n in names if n not in order]
