"""Suite-wide test configuration: the ``closed_loop`` marker and the fixtures every folder shares.

A closed-loop test runs a tracker in a loop with its state fed back (``simulate``, a loop of
``tracker.step``, the benchmarks' ``plant.run``, a CLI run). Its figures accumulate floating
point over hundreds of steps, so these are the tests that would show a run that depends on the
last bits of a CPU's arithmetic. ``.ci/run`` runs them a second time on other floating-point
paths (numba's JIT off, one BLAS thread on another kernel, numpy's SIMD dispatch off):
``python -m pytest -m closed_loop``. ``-m "not closed_loop"`` is the fast, open-loop part.
"""

from __future__ import annotations

import pytest

import speedratio_pin as srp

#: The test modules whose tests run closed loops (by module name, without ``.py``).
CLOSED_LOOP_MODULES = frozenset({
    "test_any_urdf", "test_benchmarks", "test_cli", "test_compiled", "test_examples",
    "test_extension_path", "test_extension_strategy", "test_guarantees", "test_hostile_runtime",
    "test_joint_kinds", "test_lead", "test_random_tasks", "test_scenarios", "test_servos",
    "test_singular", "test_stages", "test_sweep", "test_taskfile", "test_tracker",
    "test_urdf_classes", "test_degraded", "test_lookahead", "test_redundant_ranges",
    "test_benchmark_campaign", "test_singular_cases",
})  # fmt: skip


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "closed_loop: runs a tracker in a feedback loop (tests/conftest.py)"
    )


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        module = getattr(item, "module", None)
        if module is not None and module.__name__ in CLOSED_LOOP_MODULES:
            item.add_marker(pytest.mark.closed_loop)


@pytest.fixture(scope="module")
def example():
    """The paper's run (``srp.paper_example()``): the 6R, the lamina, θ0, gains, limits."""
    return srp.paper_example()


@pytest.fixture(scope="module")
def ur5():
    """The UR5 of example-robot-data."""
    return srp.Robot.from_example("ur5")
