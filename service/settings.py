"""Service settings: one pydantic-settings class, read from GRASP_SOCIETY_* variables."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


def _default_cache() -> Path:
    return Path.home() / ".cache" / "grasp-society"


class Settings(BaseSettings):
    """Everything a deployment may set; e.g. GRASP_SOCIETY_CACHE_DIR=/var/cache/gs."""

    model_config = SettingsConfigDict(env_prefix="GRASP_SOCIETY_", extra="ignore")

    cache_dir: Path = Field(
        default_factory=_default_cache, description="folder of cached workspace models"
    )
    database: Path = Field(
        default=Path("grasp-society.sqlite3"), description="SQLite file of plans and jobs"
    )
    workspace_resolution: float = Field(
        default=0.00635, gt=0, le=0.05, description="workspace bin edge [m] (0.25 in)"
    )
    api_key: SecretStr | None = Field(
        default=None, description="when set, routes that write need header X-API-Key"
    )
    uploads_dir: Path | None = Field(
        default=None, description="uploaded hands (default: <cache_dir>/uploaded-hands)"
    )
    workers: int = Field(default=2, ge=1, le=64, description="plan processes at once")
    deadline_grace_s: float = Field(
        default=5.0, ge=0, le=600, description="past a plan's deadline, the hard stop [s]"
    )
    max_body_bytes: int = Field(
        default=1_000_000, ge=1_000, le=100_000_000, description="largest request body accepted"
    )
    workspace_samples: int = Field(
        default=2**18, ge=2**8, le=2**22, description="joint-space samples per finger"
    )
    max_queued: int = Field(
        default=32,
        ge=0,
        le=10_000,
        description="plans waiting for a plan process beyond those running; more: 503",
    )
    warm_up: bool = Field(
        default=True, description="build the bundled hands' workspace models at startup"
    )
    build_timeout_s: float = Field(
        default=1800, gt=0, le=86_400, description="the longest one workspace build may run [s]"
    )


def uploads_folder(settings: Settings) -> Path:
    return settings.uploads_dir or settings.cache_dir / "uploaded-hands"


@cache
def get_settings() -> Settings:
    """The process's settings, read from the environment once."""
    return Settings()
