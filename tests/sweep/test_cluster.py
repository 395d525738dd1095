"""The sweep's LocalCluster listens on loopback only: scheduler, workers and dashboard."""

from __future__ import annotations

import sys
import types

import pytest

from ftrobot.sweep.cluster import LOCAL_HOST, _dashboard_address, sweep_client

psutil = pytest.importorskip("psutil")


def listening(process: object) -> set[tuple[str, int]]:
    """(address, port) of the TCP sockets ``process`` listens on."""
    conns = process.net_connections(kind="inet")  # type: ignore[attr-defined]
    return {(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN}


def test_dashboard_address_spells_out_the_host(monkeypatch: pytest.MonkeyPatch) -> None:
    """Dask binds a bare ':8787' to every address, so the host is always given."""
    monkeypatch.setitem(sys.modules, "bokeh", types.ModuleType("bokeh"))
    address = _dashboard_address()
    assert address in (f"{LOCAL_HOST}:8787", f"{LOCAL_HOST}:0")
    monkeypatch.setitem(sys.modules, "bokeh", None)  # import bokeh now fails
    assert _dashboard_address() is None


def test_local_cluster_listens_on_loopback_only() -> None:
    me = psutil.Process()
    before = listening(me)
    # children of this test process from before (a shared Chromium's chromedriver, a
    # shared worker of the sweep tests) are not this cluster's
    older = {p.pid for p in me.children(recursive=True)}
    with sweep_client(workers=1, quiet=True) as client:
        assert client.scheduler.address.startswith(f"tcp://{LOCAL_HOST}:")
        mine = listening(me) - before
        children = [listening(p) for p in me.children(recursive=True) if p.pid not in older]
        sockets = mine.union(*children)
        # The scheduler and its HTTP server here, the worker and its nanny in the children.
        assert len(mine) >= 2 and any(children), (mine, children)
        assert {ip for ip, _ in sockets} == {LOCAL_HOST}, sockets
