"""Server settings, read once from the environment (prefix ``WEBEYETRACK_``) or passed explicitly.

``DATABASE_URL`` (without prefix) is honoured too, as is usual for hosted PostgreSQL. Without it the
server uses an embedded SQLite database (WAL mode) at ``<data_dir>/webeyetrack.sqlite3``.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from webeyetrack import paths


class Settings(BaseSettings):
    """Every tunable of the study server, with its default. Sizes in bytes, rates per second."""

    model_config = SettingsConfigDict(env_prefix="WEBEYETRACK_", extra="ignore")

    data_dir: Path = Field(default=paths.DEFAULT_DATA_DIR, description="SQLite database and uploaded stimuli")
    database_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("WEBEYETRACK_DATABASE_URL", "DATABASE_URL"),
        description="SQLAlchemy URL; postgresql://... selects PostgreSQL (driver psycopg 3)",
    )
    cors_origins: list[str] = Field(
        default_factory=list,
        description="extra origins allowed by CORS; empty = only the server's own origin (no CORS headers)",
    )
    cross_origin_isolation: Literal["auto", "on", "off"] = Field(
        default="auto",
        description="COOP same-origin / COEP require-corp, which make pages cross-origin isolated so that "
                    "the tracker may run wasm threads (meshThreads 'auto' takes 2). 'auto': on every "
                    "response except the participant page, which asks for it (/study/?isolate=1) only for a "
                    "study whose stimuli all come from this server (a URL stimulus from elsewhere would be "
                    "blocked under COEP). 'on': every response, the participant page too. 'off': none. "
                    "Isolated responses also send CORP cross-origin, so that isolated pages elsewhere may "
                    "load the assets. 1/true and 0/false mean on and off",
    )
    public_base_url: str | None = Field(default=None, description="base URL printed in participant links")
    run_migrations: bool = Field(default=True, description="apply Alembic migrations at startup")

    # Size limits
    max_request_bytes: int = Field(default=2_000_000, gt=0, description="any JSON request body")
    max_upload_bytes: int = Field(default=8_000_000, gt=0, description="multipart body of an image upload")
    max_image_bytes: int = Field(default=5_000_000, gt=0, description="one uploaded stimulus image")
    max_image_pixels: int = Field(default=4096 * 4096, gt=0, description="width*height of a stimulus image")
    max_recording_chunk_bytes: int = Field(default=8 * 1024 * 1024, gt=0, description="one recording chunk (8 MiB)")
    max_recording_complete_bytes: int = Field(
        default=64_000_000, gt=0, description="the JSON body completing a recording (it carries the timeline)")
    max_recordings_per_session: int = Field(default=10, gt=0, description="recordings one session may start")

    # Recording retention (each study's retention_days) is applied at start-up and then this often
    recording_purge_interval_s: float = Field(default=3600.0, gt=0, description="seconds between retention runs")

    # Rate limits (token buckets)
    ingest_rate_per_s: float = Field(default=20.0, gt=0, description="requests per participant session")
    ingest_burst: int = Field(default=60, gt=0)
    session_create_per_min: float = Field(default=30.0, gt=0, description="new sessions per client IP")
    session_create_burst: int = Field(default=30, gt=0)
    rate_limit_storage: Literal["memory", "database"] | None = Field(
        default=None,
        description="where rate-limit state lives: 'database' (shared by every server process; the default on "
                    "PostgreSQL) or 'memory' (this process only; the default on SQLite, which runs one process)",
    )

    # Reverse proxies
    trusted_proxies: list[str] = Field(
        default_factory=list,
        description="addresses or networks (CIDR) of reverse proxies whose X-Forwarded-For is believed; "
                    "empty = none: the client address is the TCP peer's, whatever the headers say",
    )

    @field_validator("cross_origin_isolation", mode="before")
    @classmethod
    def _isolation_words(cls, v):
        if isinstance(v, bool):
            return "on" if v else "off"
        if isinstance(v, str):
            w = v.strip().lower()
            return {"1": "on", "true": "on", "yes": "on", "0": "off", "false": "off", "no": "off"}.get(w, w)
        return v

    @field_validator("trusted_proxies")
    @classmethod
    def _networks(cls, value: list[str]) -> list[str]:
        for item in value:
            try:
                ipaddress.ip_network(item.strip(), strict=False)
            except ValueError:
                raise ValueError(f"trusted_proxies: {item!r} is not an IP address or network") from None
        return [item.strip() for item in value]

    @field_validator("database_url")
    @classmethod
    def _psycopg3(cls, value: str | None) -> str | None:
        """``postgresql://`` and ``postgres://`` mean the installed driver, psycopg 3."""
        if not value:
            return None
        for prefix in ("postgresql://", "postgres://"):
            if value.startswith(prefix):
                return "postgresql+psycopg://" + value[len(prefix) :]
        return value

    @property
    def shared_rate_limits(self) -> bool:
        """Whether rate limits are kept in the database (see ``rate_limit_storage``)."""
        if self.rate_limit_storage is None:
            return not self.sqlalchemy_url.startswith("sqlite")
        return self.rate_limit_storage == "database"

    @property
    def sqlalchemy_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(Path(self.data_dir) / 'webeyetrack.sqlite3').resolve()}"

    @property
    def stimuli_dir(self) -> Path:
        return Path(self.data_dir) / "stimuli"

    @property
    def recordings_dir(self) -> Path:
        """Consented webcam recordings (``server/recordings.py``), outside the database."""
        return Path(self.data_dir) / "recordings"
