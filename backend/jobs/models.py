"""SQLAlchemy 2 models: users (hashed API keys), jobs (the record of truth), measurements."""
from __future__ import annotations

from datetime import datetime, timezone
from typing import Optional

from sqlalchemy import JSON, Boolean, DateTime, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

STATES = ("queued", "running", "succeeded", "failed", "cancelled", "interrupted")
TERMINAL = ("succeeded", "failed", "cancelled")


def utcnow() -> datetime:
    return datetime.now(timezone.utc).replace(tzinfo=None)  # naive UTC in every backend


class Base(DeclarativeBase):
    pass


class User(Base):
    __tablename__ = "users"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    key_hash: Mapped[Optional[str]] = mapped_column(String(64), unique=True, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime, default=utcnow)


class Job(Base):
    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    kind: Mapped[str] = mapped_column(String(50), index=True)
    state: Mapped[str] = mapped_column(String(20), index=True, default="queued")
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    #: The column that held the scenario before it moved to ``job_scenarios`` (kept, empty:
    #: :meth:`Store.migrate` moves an older database's scenarios out of it at the start).
    legacy_scenario_json: Mapped[str] = mapped_column("scenario_json", Text, default="", deferred=True)
    scenario_hash: Mapped[str] = mapped_column(String(64), index=True, default="")
    created_at: Mapped[datetime] = mapped_column(DateTime, default=utcnow, index=True)
    started_at: Mapped[Optional[datetime]] = mapped_column(DateTime, nullable=True)
    finished_at: Mapped[Optional[datetime]] = mapped_column(DateTime, nullable=True)
    heartbeat_at: Mapped[Optional[datetime]] = mapped_column(DateTime, nullable=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)       # starts on a worker
    dispatches: Mapped[int] = mapped_column(Integer, default=0)     # submissions to Dask
    engine_key: Mapped[Optional[str]] = mapped_column(String(64), nullable=True, index=True)
    worker: Mapped[Optional[str]] = mapped_column(String(200), nullable=True)
    worker_pid: Mapped[Optional[int]] = mapped_column(Integer, nullable=True)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    cancel_requested_at: Mapped[Optional[datetime]] = mapped_column(DateTime, nullable=True)
    error: Mapped[str] = mapped_column(Text, default="")
    metrics: Mapped[dict] = mapped_column(JSON, default=dict)
    result_dir: Mapped[Optional[str]] = mapped_column(String(300), nullable=True)  # relative to data dir

    #: The scenario, in a table of its own: SQLite rewrites a whole row on every ``UPDATE``,
    #: and a job's row is updated on each state change (dispatch, claim, heartbeats, outcome)
    #: while its scenario (up to the body limit; 48 kB for the Solares preset) never changes.
    #: Loaded only where asked for (``Store.get(light=False)``, the claim); else reading it raises.
    scenario_row: Mapped[Optional["JobScenario"]] = relationship(lazy="raise", uselist=False,
                                                                 cascade="all, delete-orphan",
                                                                 passive_deletes=True)  # the database's ON DELETE CASCADE

    __table_args__ = (Index("ix_jobs_user_hash", "user_id", "scenario_hash", "state"),)

    @property
    def scenario_json(self) -> str:
        """The canonical scenario JSON the job was submitted with (``{}`` if none was stored)."""
        r = self.scenario_row
        return "{}" if r is None else r.text


class JobScenario(Base):
    """A job's canonical scenario JSON, written once at submission and never updated."""
    __tablename__ = "job_scenarios"
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    text: Mapped[str] = mapped_column(Text)


class Measurement(Base):
    __tablename__ = "measurements"
    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    kind: Mapped[str] = mapped_column(String(20), default="measurement")  # measurement | profile
    filename: Mapped[str] = mapped_column(String(300))
    format: Mapped[str] = mapped_column(String(20), default="")
    size: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(DateTime, default=utcnow)
    channels: Mapped[list] = mapped_column(JSON, default=list)  # per channel: name, quantity, unit, fs, t0, n
    path: Mapped[str] = mapped_column(String(300))  # relative to the data dir


class EngineLease(Base):
    """Which engine may dispatch and reconcile the jobs of this database (one row).

    The holder renews it by incrementing ``beat``; another API process whose engine sees the
    same ``beat`` for longer than the lease time takes it over (clock-free: each side times
    with its own monotonic clock). See :mod:`backend.jobs.engine`.
    """
    __tablename__ = "engine_lease"
    name: Mapped[str] = mapped_column(String(20), primary_key=True, default="engine")
    owner: Mapped[str] = mapped_column(String(200))
    beat: Mapped[int] = mapped_column(Integer, default=0)
    acquired_at: Mapped[datetime] = mapped_column(DateTime, default=utcnow)
