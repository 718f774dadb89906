"""Shared fixtures and markers of the suite (helpers live in the ``*_support.py`` modules).

Markers: ``browser`` (needs headless Chromium, see browser_support.py).
Fixtures: ``chromium`` (a headless browser, from browser_support), ``app_server`` (starts
apps for one test module and closes them after it).
"""

from __future__ import annotations

import pytest
from app_support import thread_alive
from browser_support import chromium  # noqa: F401  (a fixture, shared here)

from puu2r_viz.app import start_app


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "browser: drives headless Chromium (browser_support)")


@pytest.fixture(scope="module")
def app_server(tmp_path_factory):
    """``app_server(**start_app_kwargs)`` starts an app on a free loopback port, exports in a
    fresh temporary folder; every app it started is closed after the module, its
    simulation thread joined."""
    apps = []

    def start(**kwargs):
        kwargs.setdefault("export_dir", tmp_path_factory.mktemp("exports"))
        a = start_app("127.0.0.1", 0, **kwargs)
        apps.append(a)
        return a

    yield start
    for a in apps:
        a.close()
        assert not thread_alive(a.runner)
