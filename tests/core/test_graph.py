"""Unit tests of ftmanip.core.graph.dependency_order (Kahn's algorithm, stable in names order)."""

from __future__ import annotations

import itertools
import random

from ftmanip.core.graph import dependency_order


def _respects(order, edges):
    pos = {n: i for i, n in enumerate(order)}
    return all(pos[a] < pos[b] for a, b in edges if a != b and a in pos and b in pos)


def test_no_edges_keeps_the_names_order():
    names = ["d", "b", "a", "c"]
    assert dependency_order(names, []) == (names, [])


def test_a_source_comes_before_its_destination():
    order, left = dependency_order(["plant", "controller", "trajectory"],
                                   [("trajectory", "controller"), ("controller", "plant")])
    assert left == []
    assert order == ["trajectory", "controller", "plant"]


def test_stable_ties_follow_the_names_order():
    # b and c both depend only on a: they keep their declared order, d (free) stays in front of them
    names = ["a", "d", "c", "b"]
    order, left = dependency_order(names, [("a", "c"), ("a", "b")])
    assert order == ["a", "d", "c", "b"]
    assert left == []


def test_self_loops_and_repeated_edges_are_ignored():
    names = ["x", "y"]
    assert dependency_order(names, [("x", "x"), ("y", "x"), ("y", "x"), ("y", "y")]) == (["y", "x"], [])


def test_a_cycle_is_left_out_in_names_order_and_the_rest_ordered():
    names = ["e", "c", "a", "b", "d"]
    # a -> b -> c -> a is a loop; d reads c (downstream of the loop), e is free
    order, left = dependency_order(names, [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")])
    assert order == ["e"]
    assert left == ["c", "a", "b", "d"]  # everything on or behind the loop, in names order


def test_a_two_component_algebraic_loop():
    order, left = dependency_order(["p", "q", "r"], [("p", "q"), ("q", "p"), ("r", "p")])
    assert order == ["r"]
    assert left == ["p", "q"]


def test_order_and_left_partition_the_names():
    rng = random.Random(7)
    for trial in range(200):
        n = rng.randint(1, 8)
        names = [f"n{i}" for i in rng.sample(range(20), n)]
        edges = [(rng.choice(names), rng.choice(names)) for _ in range(rng.randint(0, 12))]
        order, left = dependency_order(names, edges)
        assert sorted(order + left) == sorted(names)
        assert not set(order) & set(left)
        assert _respects(order, edges)
        assert left == [m for m in names if m in left]  # names order
        # determinism: the same input gives the same answer, a generator of edges too
        assert dependency_order(list(names), iter(list(edges))) == (order, left)


def test_acyclic_graphs_are_ordered_completely():
    rng = random.Random(11)
    for trial in range(200):
        n = rng.randint(1, 9)
        names = [f"c{i}" for i in range(n)]
        rank = names[:]
        rng.shuffle(rank)  # a hidden topological order: edges only go forward in it
        edges = [(a, b) for a, b in itertools.combinations(rank, 2) if rng.random() < 0.3]
        rng.shuffle(edges)
        order, left = dependency_order(names, edges)
        assert left == []
        assert _respects(order, edges)


def test_the_order_of_edges_does_not_matter():
    names = ["a", "b", "c", "d", "e"]
    edges = [("a", "c"), ("b", "c"), ("c", "e"), ("d", "e"), ("b", "d")]
    expected = dependency_order(names, edges)
    for perm in itertools.permutations(edges):
        assert dependency_order(names, perm) == expected


def test_the_input_names_are_not_modified():
    names = ["b", "a"]
    edges = [("a", "b")]
    dependency_order(names, edges)
    assert names == ["b", "a"] and edges == [("a", "b")]
