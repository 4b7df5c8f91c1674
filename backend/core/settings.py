"""The one settings class of the service (environment variables, ``TRACKVIB_`` prefix).

| variable                     | default                                   |
|------------------------------|-------------------------------------------|
| TRACKVIB_DATA_DIR            | ``./trackvib-data``                       |
| TRACKVIB_DB_URL              | SQLite (WAL) at ``<data dir>/trackvib.db`` |
| DASK_SCHEDULER_ADDRESS       | none: embedded LocalCluster on 127.0.0.1  |
| TRACKVIB_HOST / _PORT        | 127.0.0.1 / 8000                          |
| TRACKVIB_WORKERS             | 2 local worker processes (1 thread each)  |
| TRACKVIB_ENGINE              | ``pool`` (embedded: own worker processes); ``dask``: a LocalCluster |
| TRACKVIB_UPLOAD_LIMIT        | 64 MiB per upload                         |
| TRACKVIB_QUEUE_LIMIT         | 1000 queued jobs, then 429                |
| TRACKVIB_CONCURRENCY         | jobs in the engine at once (default: workers) |

Limits (every one is stated in the OpenAPI document too; an admin raises them here):

| variable                     | default                                   |
|------------------------------|-------------------------------------------|
| TRACKVIB_BODY_LIMIT          | 16 MiB per request body (uploads: TRACKVIB_UPLOAD_LIMIT) |
| TRACKVIB_UPLOAD_MAX_SAMPLES  | 16 Mi numbers read from one upload, all channels together |
| TRACKVIB_MAX_SENSORS / _CARS / _LAYERS / _PROFILE_POINTS / _LIST_ITEMS | 64 / 100 / 20 / 200 000 / 10 000 |
| TRACKVIB_MAX_JOB_MEMORY / _SECONDS | 4 GiB / 6 h estimated by the cost model before queueing |
| TRACKVIB_USER_QUEUE_LIMIT    | 100 queued jobs per user (TRACKVIB_QUEUE_LIMIT: all users) |
| TRACKVIB_REQUEST_WORKERS     | 2 processes that parse bodies and uploads off the event loop |
"""
from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Literal, Optional

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[2]


def _is_loopback(host: str) -> bool:
    if host in ("localhost",):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Service settings; every field can be set by ``TRACKVIB_<FIELD>`` in the environment."""

    model_config = SettingsConfigDict(env_prefix="TRACKVIB_", extra="ignore")

    data_dir: Path = Field(Path("trackvib-data"), description="Results, uploads and the SQLite database live here [-]")
    db_url: Optional[str] = Field(None, description="SQLAlchemy URL; None: SQLite (WAL) in the data dir; postgresql://... for PostgreSQL (psycopg) [-]")
    dask_scheduler_address: Optional[str] = Field(
        None, validation_alias=AliasChoices("DASK_SCHEDULER_ADDRESS", "TRACKVIB_DASK_SCHEDULER_ADDRESS"),
        description="tcp://host:port of a running Dask scheduler; None: embedded LocalCluster [-]")
    host: str = Field("127.0.0.1", description="Bind address of the API [-]")
    port: int = Field(8000, ge=0, le=65535, description="Port of the API [-]")
    workers: int = Field(2, ge=1, le=256, description="Worker processes of the embedded engine (one job at a time each) [-]")
    engine: Literal["pool", "dask"] = Field(
        "pool", description="Embedded mode's engine: 'pool' (the API's own worker processes, fed over pipes) or "
                            "'dask' (a Dask LocalCluster, as before); ignored with DASK_SCHEDULER_ADDRESS [-]")
    upload_limit: int = Field(64 * 1024 * 1024, gt=0, description="Largest accepted upload [bytes]")
    queue_limit: int = Field(1000, ge=1, description="Queued jobs beyond which submissions get 429 [-]")
    concurrency: Optional[int] = Field(None, ge=1, description="Jobs handed to the engine at once; None: number of worker threads [-]")
    max_attempts: int = Field(3, ge=1, description="Starts of one job before it is marked failed [-]")
    heartbeat_interval: float = Field(1.0, gt=0, description="Progress/heartbeat write period of a running job [s]")
    heartbeat_timeout: float = Field(30.0, gt=0, description="A running job without heartbeat for this long is lost and re-queued [s]")
    cancel_grace: float = Field(10.0, gt=0, description="A cancelled job that has not stopped after this long gets its worker restarted [s]")
    poll_interval: float = Field(0.25, gt=0, description="Dispatcher/reconciler loop period [s]")
    require_keys: Optional[bool] = Field(None, description="Require API keys; None: only when binding outside loopback [-]")
    local_user: str = Field("local", description="User that key-less requests act as when keys are not required [-]")
    analysis_modules: list[str] = Field(default_factory=list, description="Analysis plug-in modules (docs/plugins.md), imported by the API, its request processes, the workers and the CLI [-]")
    frontend_dir: Optional[Path] = Field(None, description="Static frontend folder served at /; None: <repo>/frontend if it holds index.html [-]")
    validation_ttl: float = Field(24 * 3600.0, gt=0, description="Age after which POST /api/v1/validation recomputes the table [s]")

    # ---------------------------------------------------------------- limits (issue 18)
    body_limit: int = Field(16 * 1024 * 1024, gt=0, description="Largest request body of every route but the upload [bytes]")
    upload_max_samples: int = Field(16 * 2**20, gt=0, description="Most numbers read from one upload, all channels and time axes together [-]")
    max_sensors: int = Field(64, ge=1, description="Most sensors in a scenario [-]")
    max_cars: int = Field(100, ge=1, description="Most cars in a train [-]")
    max_layers: int = Field(20, ge=1, description="Most continuum layers of a track [-]")
    max_profile_points: int = Field(200_000, ge=2, description="Most points of a rail profile (position and elevation each) [-]")
    max_list_items: int = Field(10_000, ge=1, description="Most items of any other list of a scenario (defects, passages, records) [-]")
    max_job_memory: float = Field(4 * 2.0**30, gt=0, description="Largest memory a job may need by the cost model's estimate [bytes]")
    max_job_seconds: float = Field(6 * 3600.0, gt=0, description="Longest run a job may need by the cost model's estimate [s]")
    user_queue_limit: int = Field(100, ge=1, description="Queued jobs of one user beyond which their submissions get 429 [-]")
    request_workers: int = Field(2, ge=1, le=32, description="Processes that parse and validate request bodies and uploads off the event loop [-]")
    request_memory_limit: int = Field(2 * 2**30, ge=256 * 2**20, description="Address-space limit of each of those processes [bytes]")
    request_timeout: float = Field(60.0, gt=0, description="Longest parse/validation of one request before it is refused [s]")
    allowed_hosts: list[str] = Field(default_factory=list, description="Host names the API answers to besides localhost/127.0.0.1/::1 (key-less loopback mode), or the only ones (keys required; empty: any) [-]")
    engine_lease_ttl: float = Field(15.0, gt=0, description="An engine whose lease on the database was not renewed for this long is taken over by a standby API [s]")

    # ---------------------------------------------------------------- derived
    @property
    def database_url(self) -> str:
        if self.db_url:
            url = self.db_url
            if url.startswith("postgresql://") or url.startswith("postgres://"):
                url = "postgresql+psycopg://" + url.split("://", 1)[1]
            return url
        return f"sqlite:///{(self.data_dir / 'trackvib.db').resolve()}"

    @property
    def keys_required(self) -> bool:
        if self.require_keys is not None:
            return self.require_keys
        return not _is_loopback(self.host)

    @property
    def embedded(self) -> bool:
        return not self.dask_scheduler_address

    @property
    def results_dir(self) -> Path:
        return self.data_dir / "results"

    @property
    def uploads_dir(self) -> Path:
        return self.data_dir / "measurements"

    def static_dir(self) -> Optional[Path]:
        d = self.frontend_dir or (REPO_ROOT / "frontend")
        return d if (d / "index.html").is_file() else None

    def worker_config(self) -> dict:
        """What a job task needs on a worker (plain, picklable) -- and no secret: the Dask
        scheduler holds every task's arguments in clear (a message broker would store them),
        so the database URL, which can carry a password, is not among them. A worker opens
        the database of its own ``TRACKVIB_DB_URL`` (:meth:`worker_env` in embedded mode)."""
        return {"data_dir": str(self.data_dir.resolve()), "modules": list(self.analysis_modules),
                "heartbeat_interval": self.heartbeat_interval}

    def worker_env(self) -> dict:
        """Environment of the embedded LocalCluster's worker processes: the database URL,
        handed to each nanny in this process (never through the scheduler)."""
        return {"TRACKVIB_DB_URL": self.database_url}

    def limits(self) -> dict:
        """The scenario limits (plain, picklable: handed to the request processes)."""
        return {"body_limit": self.body_limit, "max_sensors": self.max_sensors, "max_cars": self.max_cars,
                "max_layers": self.max_layers, "max_profile_points": self.max_profile_points,
                "max_list_items": self.max_list_items, "max_job_memory": self.max_job_memory,
                "max_job_seconds": self.max_job_seconds, "upload_max_samples": self.upload_max_samples}
