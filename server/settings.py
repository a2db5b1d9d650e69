"""Settings of the study server, read from ``ICPL_*`` environment variables and a ``.env`` file.

Every process (each uvicorn worker, each command) builds its own ``Settings()``; nothing here is
created at import time.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_STUDY = Path(__file__).parent / "studies" / "pilot.toml"
"""The study that ships with the project: the paper's pilot (section 6)."""


class Settings(BaseSettings):
    """Server settings.

    Attributes:
        database_url: any SQLAlchemy URL; a SQLite file by default (its folder is created).
        study_file: the TOML study definition new participants join.
        static_dir: the browser UI's folder, served at ``/static`` when it exists.
        max_body_bytes: the largest request body accepted (413 beyond it).
        sqlite_busy_timeout_ms: how long a SQLite writer waits for the lock before failing.
        public_url: the address printed in the participant link.
        experimenter_token: the experimenter's bearer token, if you choose it (at least 16
            characters); when unset, ``icpl serve`` generates one at first start and prints it once.
    """

    model_config = SettingsConfigDict(env_prefix="ICPL_", env_file=".env", extra="ignore")

    database_url: str = "sqlite:///var/icpl.sqlite3"
    study_file: Path = DEFAULT_STUDY
    static_dir: Path = Path("static")
    max_body_bytes: int = Field(default=16_384, ge=256, le=1_048_576)
    sqlite_busy_timeout_ms: int = Field(default=15_000, ge=0)
    public_url: str = "http://127.0.0.1:8000"
    experimenter_token: SecretStr | None = Field(default=None, min_length=16, max_length=200)
