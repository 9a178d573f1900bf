"""Settings of the service, read from the environment with the prefix ``FITREF_``.

Nothing here touches the disk: the data directory and the database are
created when the application starts (``service.db.init_database``), so that
``from service.main import app`` has no side effects.
"""
from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from reference.datasets.dataset_file import DATASETS_DIR

__all__ = ["Settings", "get_settings", "default_data_dir"]


def default_data_dir() -> Path:
    """``$XDG_DATA_HOME/fitref``, else ``~/.local/share/fitref``."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "fitref"


class Settings(BaseSettings):
    """Every tunable of the service; each can be set as ``FITREF_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="FITREF_", extra="ignore")

    data_dir: Path = Field(default_factory=default_data_dir, description="Directory of the SQLite file and the secret key.")
    database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL; default an SQLite file in data_dir (e.g. postgresql+psycopg://postgres@127.0.0.1/test).",
    )
    datasets_dir: Path = Field(default=DATASETS_DIR, description="Directory holding the open suite and its manifest.json.")
    load_open_suite: bool = Field(default=True, description="Load the open suite into the database at start-up.")
    auto_migrate: bool = Field(default=True, description="Apply migrations and load the suite when the app starts.")
    secret_key: str | None = Field(
        default=None, description="Secret from which blind datasets are seeded; default a key kept in data_dir/secret_key."
    )
    public_url: str | None = Field(
        default=None, description="The service's public address, named on certificates for their verification; "
                                  "default the address each request came to.")
    max_body_bytes: int = Field(default=1024 * 1024, description="Largest request body accepted by a route without a "
                                                                 "limit of its own, in bytes.")
    max_batch: int = Field(default=1000, description="Most evaluations in one POST /v1/evaluations.")
    evaluation_max_body_bytes: int | None = Field(
        default=None, description="Largest body of POST /v1/evaluations, in bytes; default sized from max_batch "
                                  "(64 KiB + 4 KiB per result).")
    fit_max_points: int = Field(default=2000, description="Most points in one POST /v1/fits.")
    fit_max_body_bytes: int | None = Field(
        default=None, description="Largest body of POST /v1/fits, in bytes; default sized from fit_max_points "
                                  "(64 KiB + 320 bytes per point: three numbers of up to about 100 characters).")
    fit_timeout_s: float = Field(default=30.0, description="Wall-clock limit of one POST /v1/fits, and of one blind "
                                                           "dataset of a test run, in seconds.")
    fit_max_digits: int = Field(default=50, description="Most significant digits a POST /v1/fits may ask for.")
    fit_concurrency: int = Field(default=1, description="Reference fits and blind datasets certified at the same time "
                                                        "(each in its own process).")
    queue_max: int = Field(default=8, description="Most jobs (reference fits, blind datasets) waiting in the job queue; "
                                                  "more are answered 503 with Retry-After.")
    queue_in_process: bool = Field(
        default=True, description="The server process drains the job queue itself (fit_concurrency fits at a time); "
                                  "false when `fitref worker` processes drain it.")
    scoring_queue_size: int = Field(
        default=1_000_000, description="Evaluation requests whose scoring is larger than this (data points × results, "
                                       "summed over the request's results) are scored as jobs on the job queue, like "
                                       "reference fits: bounded by queue_max (503 with Retry-After), drained by "
                                       "`fitref serve` or `fitref worker`, stopped when the client hangs up.")
    scoring_timeout_s: float = Field(default=300.0, description="Wall-clock limit of one queued scoring job, in "
                                                                "seconds (answered 422 past it).")
    evaluation_concurrency: int = Field(
        default=2, description="Evaluation requests handled at the same time by one server process (threads: the "
                               "database work, and waiting for a scoring worker).")
    scoring_workers: int = Field(
        default=2, description="Scoring worker processes of one server process: comparisons run there, each with its own "
                               "precision state, so that no request waits on another's arithmetic; 0 scores in the "
                               "server's threads, one at a time (the offline path's lock).")
    run_max_open: int = Field(default=3, description="Most test runs one participant may have open at once (ordered, "
                                                     "results not yet in); more are answered 429.")
    runs_per_hour: int = Field(default=10, description="Most test runs one participant may order in an hour; more are "
                                                       "answered 429 with Retry-After.")
    run_max_datasets: int = Field(default=24, description="Most blind datasets in one test run.")
    run_max_points: int = Field(default=200, description="Most points in each blind dataset of a test run.")
    run_max_scan_points: int = Field(
        default=3000, description="Most points in each blind scanned dataset (simulated scans fit in seconds at this size).")

    def body_limits(self) -> dict[tuple[str, str], int]:
        """The routes with a body limit of their own: (method, path) -> bytes; others take ``max_body_bytes``."""
        evaluations = self.evaluation_max_body_bytes or 64 * 1024 + 4096 * max(1, self.max_batch)
        fits = self.fit_max_body_bytes or 64 * 1024 + 320 * max(1, self.fit_max_points)
        return {("POST", "/v1/evaluations"): evaluations, ("POST", "/v1/fits"): fits}

    @property
    def url(self) -> str:
        """The database URL actually used."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(Path(self.data_dir) / 'fitref.db').as_posix()}"


@lru_cache
def get_settings() -> Settings:
    return Settings()
