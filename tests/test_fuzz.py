"""The fuzz corpus' fast slice (tests/fuzz.py; the whole corpus is `make fuzz`): 30 mutated
characters, each in its own subprocess at the filter's defaults, end in a valid output or a
refusal in the user's terms, and the process goes on working after either."""

from __future__ import annotations

import os

import fuzz
import numpy as np
import pytest


def test_the_fast_slice_covers_every_mutation():
    assert {c.mutation for c in fuzz.fast_slice(fuzz.corpus())} == set(fuzz.MUTATIONS)
    assert len(fuzz.corpus()) >= 300


def test_mutations_are_reproducible_from_their_seed():
    V = np.random.default_rng(0).random((50, 3))
    F = np.random.default_rng(1).integers(0, 50, (80, 3))
    for mutation in fuzz.MUTATIONS:
        case = fuzz.Case("any", mutation, 1.0 if mutation == "noise" else 0.0)
        first, second = fuzz.mutate(V, F, case), fuzz.mutate(V, F, case)
        assert np.array_equal(first[0], second[0], equal_nan=True)
        assert np.array_equal(first[1], second[1])
        assert not (np.array_equal(first[0], V, equal_nan=True) and np.array_equal(first[1], F))


@pytest.mark.slow
def test_the_fast_slice_neither_crashes_nor_hangs():
    limit = float(os.environ.get("SDSTYLIZE_FUZZ_TIME_LIMIT", fuzz.TIME_LIMIT))
    results = fuzz.run(fuzz.fast_slice(fuzz.corpus()), time_limit=limit, log=lambda _: None)
    failures = [fuzz.describe(r) for r in results if r["outcome"] in fuzz.FAILURES]
    assert not failures, "\n".join(failures)
    assert len(results) == 30
