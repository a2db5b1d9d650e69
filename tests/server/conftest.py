"""Server fixtures; ``backend`` runs every test that uses a database against SQLite and PostgreSQL.

The PostgreSQL runs need ``ICPL_TEST_POSTGRES_URL`` (``.ci/run`` starts a server on 127.0.0.1
and sets it). Without it they are skipped, except under ``CI=true``, where they fail: in CI they
always run.
"""

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.server.helpers import (
    BACKENDS,
    POSTGRES_VARIABLE,
    LiveServer,
    fresh_database,
    live_server,
    postgres_url,
)


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """``sqlite`` or ``postgresql`` (skipped, or failed under CI, when no PostgreSQL is configured)."""
    name: str = request.param
    if name == "postgresql" and postgres_url() is None:
        message = f"{POSTGRES_VARIABLE} is not set (.ci/run starts PostgreSQL on 127.0.0.1 and sets it)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return name


@pytest.fixture
def database_url(backend: str, tmp_path: Path) -> Iterator[str]:
    """A fresh database of ``backend`` with the real migrations applied."""
    with fresh_database(tmp_path, backend) as url:
        yield url


@pytest.fixture(scope="module")
def server(backend: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """One live server per test module and backend over its own database."""
    folder = Path(tmp_path_factory.mktemp("server"))
    with fresh_database(folder, backend) as url, live_server(folder, database_url=url) as running:
        yield running
