"""Shared pieces: a tiny campaign (6 s runs) and one LocalCluster for the module's tests."""

from __future__ import annotations

import logging

import pytest
from distributed import LocalCluster

from sdanc_ground.campaign.spec import load_spec

TINY_SETS = ("duration_s=6", "sweep.dissipation.power_w=[2.0, 3.0]")
ENGINE_COLUMNS = ["wall_s", "worker"]


def tiny_spec(runs: int = 2, *extra: str):
    """stability-margin cut to 6 s runs at two powers: runs x 2 runs of about a second each."""
    return load_spec("stability-margin", (*TINY_SETS, *extra), runs=runs)


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as c:
        yield c


def comparable(df):
    """The table without the columns that depend on the machine."""
    return df.drop(columns=ENGINE_COLUMNS).reset_index(drop=True)
