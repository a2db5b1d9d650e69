from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.server.helpers import LiveServer, live_server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """One live server per test module over its own database."""
    with live_server(Path(tmp_path_factory.mktemp("server"))) as running:
        yield running
