"""The prepared path: a value (equal and hashable when the request's path is equal), checked
once, owning what planners derive from it, and the byte-bounded cache of Cartesian ones."""

import dataclasses

import numpy as np
import pytest

from planning.errors import Unreachable
from planning.paths import joint_paths
from planning.paths.joint_paths import (checked_joint_path, checked_tip_following_path,
                                        straight_joint_path)
from planning.paths.prepared import ByteBoundedCache, PreparedPath, nbytes, path_key
from planning.paths.tip_paths import LinePath, ParabolaPath, SplinePath
from planning.planners import plan
from planning.planners.path_following import full_coefficients
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits

LINE = LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435))
DIG = ParabolaPath((3.2, -1.1), (1.2, -1.1), 0.3, (-1.9199, -3.1416))


@pytest.fixture()
def cache(monkeypatch):
    """A fresh process-wide cache for the test (the real one is shared with other tests)."""
    fresh = ByteBoundedCache(joint_paths.PREPARED_PATH_BYTES)
    monkeypatch.setattr(joint_paths, "PREPARED_TIP_PATHS", fresh)
    return fresh


def test_equal_requests_give_equal_prepared_paths(machine, cache):
    spline = np.array([[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]])
    bucket = machine.segment_lengths[2]
    a = checked_tip_following_path(machine, SplinePath(spline, bucket))
    b = checked_tip_following_path(machine, SplinePath(spline.copy(), bucket))
    assert a == b and hash(a) == hash(b)
    assert a is b                                  # a hit: the same value is kept once
    other = checked_tip_following_path(machine, SplinePath(spline + 1e-9, bucket))
    assert other != a and other is not a           # a different waypoint is a miss
    line = checked_tip_following_path(machine, LINE)
    assert line == checked_tip_following_path(machine, dataclasses.replace(LINE))
    assert line != checked_tip_following_path(machine, dataclasses.replace(
        LINE, end=(1.0 + 1e-12, -1.1)))
    assert (cache.hits, cache.misses) == (2, 4)
    # joint paths are values too (by their waypoints), but never kept globally
    waypoints = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491],
                          [0.1, -1.2, -0.8]])
    assert checked_joint_path(machine, waypoints) == checked_joint_path(machine,
                                                                        waypoints.copy())
    assert checked_joint_path(machine, waypoints) is not checked_joint_path(machine, waypoints)
    assert len(cache) == 4


def test_derived_values_are_computed_once_and_kept_with_the_path(machine, cache):
    path = checked_tip_following_path(machine, DIG)
    calls = []

    def build():
        calls.append(1)
        return np.ones(1000)

    first = path.derived("probe", build)
    assert path.derived("probe", build) is first and len(calls) == 1
    # the rod coefficients: kept, and equal to the linkage's jets evaluated afresh
    coefficients = full_coefficients(machine, path)
    assert full_coefficients(machine, checked_tip_following_path(machine, DIG)) is coefficients
    fresh = full_coefficients(machine, path.path)          # a bare path keeps nothing
    assert fresh is not coefficients
    np.testing.assert_array_equal(fresh.velocity, coefficients.velocity)
    # the cache has measured what the path holds
    assert cache.bytes == path.nbytes >= 8000 + coefficients.velocity.nbytes * 2


def test_cache_is_bounded_in_bytes_and_evicts_the_least_recently_used(machine):
    cache = ByteBoundedCache(max_bytes=200_000)
    paths = [dataclasses.replace(LINE, end=(1.0 + 0.1 * k, -1.1)) for k in range(4)]

    def prepared(tip_path):
        key = path_key(machine, "tip", tip_path)
        return cache.get(key, lambda: PreparedPath(machine, None, tip_path, key))

    first = prepared(paths[0])
    first.derived("block", lambda: np.zeros(10_000))          # 80 kB
    second = prepared(paths[1])
    second.derived("block", lambda: np.zeros(10_000))
    assert len(cache) == 2 and cache.evictions == 0
    assert prepared(paths[0]) is first                        # a hit makes it the most recent
    third = prepared(paths[2])
    third.derived("block", lambda: np.zeros(10_000))          # past 200 kB: the oldest goes
    assert cache.evictions == 1 and second not in cache and first in cache
    assert cache.bytes <= cache.max_bytes
    assert cache.bytes == sum(p.nbytes for p in (first, third))
    # a path growing alone past the budget is dropped, and still works for its caller
    big = prepared(paths[3])
    value = big.derived("huge", lambda: np.zeros(30_000))
    assert value.size == 30_000 and big not in cache and cache.bytes <= cache.max_bytes
    assert first in cache and third in cache                  # and pushes nothing else out
    assert prepared(paths[1]) is not second                   # evicted: built again (a miss)


def test_a_path_that_fails_its_check_is_not_kept(machine, cache):
    far = LinePath((3.0, -1.0), (30.0, -1.0), (-2.4, -2.4))
    for _ in range(2):
        with pytest.raises(Unreachable):
            checked_tip_following_path(machine, far)
    assert len(cache) == 0 and cache.misses == 2


def test_joint_paths_never_fill_the_global_cache(machine, cache):
    limits = RodLimits.of(machine)
    rng = np.random.default_rng(3)
    for method in ("toppra", "lspb", "quintic"):
        for _ in range(3):
            start = np.array([0.0, -1.5708, -1.0472]) + rng.uniform(-0.05, 0.05, 3)
            waypoints = np.stack([start, [0.3491, -1.0472, -0.3491], [0.1, -1.2, -0.8]])
            plan(PlanProblem(machine, JointPath(waypoints), limits), method)
    assert len(cache) == 0 and cache.bytes == 0
    plan(PlanProblem(machine, CartesianPath((LINE,)), limits), "toppra")
    assert len(cache) == 1


def test_nbytes_counts_each_array_once():
    a = np.zeros(100)
    assert nbytes([a, a, {"x": a[10:]}]) == 800
    assert nbytes((np.zeros(3), [np.ones(2)])) == 40


def test_straight_joint_path_is_the_line(machine):
    path = straight_joint_path(machine, [0.0, -1.0, -1.0], [0.2, -0.8, -0.5])
    q = path.derivatives(np.array([0.0, 0.5, 1.0]))[0]
    np.testing.assert_allclose(q[1], [0.1, -0.9, -0.75], atol=1e-15)
