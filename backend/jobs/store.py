"""The database is the record of truth: every state change of a job goes through here.

SQLite runs in WAL mode with a busy timeout (API, dispatcher and worker processes write
concurrently); PostgreSQL through psycopg. Transitions are conditional updates
(``... WHERE engine_key = :mine AND state = 'running'``), so a task that runs twice, or a
task the service has given up on, can never overwrite a newer decision.
"""
from __future__ import annotations

import hashlib
import math
import secrets
import threading
import uuid
from datetime import datetime, timedelta
from typing import Iterable, Optional

from sqlalchemy import String, bindparam, case, cast, create_engine, delete, event, func, select, text, update
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, joinedload, sessionmaker
from sqlalchemy.orm.attributes import set_committed_value

from .models import TERMINAL, Base, EngineLease, Job, JobScenario, Measurement, User, utcnow

#: Loading a job with its scenario (up to the body limit; a job's row itself no longer holds it).
_WITH_SCENARIO = joinedload(Job.scenario_row)
#: Key of the PostgreSQL advisory lock that serialises queue admission.
_ADMISSION_LOCK = 0x7472_6B76  # "trkv"


#: The admission's counts under its lock, in one statement built once (building it per call
#: was a third of the admission's CPU): queued jobs in all, the user's (``uid``), and those
#: still waiting for a dispatch (no engine key, no cancel).
_ADMISSION_COUNTS = (
    select(func.count(),
           func.coalesce(func.sum(case((Job.user_id == bindparam("uid"), 1), else_=0)), 0),
           func.coalesce(func.sum(case(((Job.engine_key.is_(None)) & (Job.cancel_requested.is_(False)), 1),
                                       else_=0)), 0))
    .select_from(Job).where(Job.state == "queued"))


class QueueFull(Exception):
    """Admission refused: ``scope`` ('queue' or 'user') holds ``limit`` queued jobs."""

    def __init__(self, scope: str, limit: int):
        super().__init__(scope, limit)
        self.scope, self.limit = scope, limit

_ENGINES: dict[str, Engine] = {}
_LOCK = threading.Lock()


def make_engine(url: str) -> Engine:
    """One SQLAlchemy engine per URL and process (cached)."""
    with _LOCK:
        eng = _ENGINES.get(url)
        if eng is not None:
            return eng
        if url.startswith("sqlite"):
            eng = create_engine(url, connect_args={"timeout": 30, "check_same_thread": False},
                                pool_size=10, max_overflow=30)

            @event.listens_for(eng, "connect")
            def _pragmas(dbapi_conn, _):  # noqa: ANN001
                cur = dbapi_conn.cursor()
                cur.execute("PRAGMA journal_mode=WAL")
                cur.execute("PRAGMA busy_timeout=30000")
                cur.execute("PRAGMA synchronous=NORMAL")
                cur.execute("PRAGMA foreign_keys=ON")
                cur.close()
        else:
            eng = create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=30)
        _ENGINES[url] = eng
        return eng


def _write_lock(s) -> None:
    """Take SQLite's write lock before a read-modify-write transaction.

    pysqlite opens a transaction only at the first INSERT/UPDATE, so a row read with
    ``with_for_update`` (ignored by SQLite) could be stale when it is written back: the engine
    cancels a job between a worker's read and its write, and the worker's write of ``running``
    overwrote the ``cancelled`` row and left the job running with no engine key, forever.
    ``BEGIN IMMEDIATE`` makes read and write one transaction; PostgreSQL has its row lock."""
    if s.get_bind().dialect.name == "sqlite":
        s.execute(text("BEGIN IMMEDIATE"))


def hash_key(key: str) -> str:
    """SHA-256 of an API key. Keys are 256-bit random tokens, so a fast hash is adequate
    (no dictionary to attack); only the hash is stored."""
    return hashlib.sha256(key.encode()).hexdigest()


def new_id() -> str:
    return uuid.uuid4().hex[:16]


class Store:
    """Job, user and measurement persistence (thread-safe: one session per call)."""

    def __init__(self, url: str, create: bool = True):
        self.url = url
        self.engine = make_engine(url)
        self.Session = sessionmaker(self.engine, expire_on_commit=False)
        if create:
            Base.metadata.create_all(self.engine)
            self.migrate()

    def migrate(self) -> int:
        """Move the scenarios an older database kept in the job row (``jobs.scenario_json``)
        to ``job_scenarios``, text unchanged, and empty that column; returns the number moved.

        One transaction: copy, then empty only what was copied (a job whose scenario row
        exists keeps that row; the column then only loses its duplicate). Idempotent, and
        safe when two API processes start on one database (SQLite: under the write lock;
        PostgreSQL: the loser of a race on the primary key rolls back and finds nothing left
        to move). Jobs written by this version never fill the old column."""
        legacy = Job.__table__.c.scenario_json
        with self.engine.connect() as c:
            if c.execute(select(Job.id).where(legacy != "").limit(1)).first() is None:
                return 0
        try:
            with self.Session.begin() as s:
                _write_lock(s)
                have = select(JobScenario.job_id)
                moved = s.execute(JobScenario.__table__.insert().from_select(
                    ["job_id", "text"], select(Job.id, legacy).where(legacy != "", Job.id.not_in(have)))).rowcount
                s.execute(update(Job).where(legacy != "", Job.id.in_(have)).values({legacy: ""})
                          .execution_options(synchronize_session=False))
                return int(moved or 0)
        except IntegrityError:  # another process moved them meanwhile
            return 0

    # ------------------------------------------------------------------ users
    def add_user(self, name: str) -> tuple[User, str]:
        """Create a user with a new API key; returns (user, key). The key is not stored."""
        key = "tv_" + secrets.token_urlsafe(32)
        with self.Session.begin() as s:
            if s.scalar(select(User).where(User.name == name)) is not None:
                raise ValueError(f"name: user {name!r} exists already")
            u = User(name=name, key_hash=hash_key(key))
            s.add(u)
        return u, key

    def ensure_user(self, name: str) -> User:
        """The user ``name``, created without a key if missing (the embedded local user)."""
        with self.Session.begin() as s:
            u = s.scalar(select(User).where(User.name == name))
            if u is None:
                u = User(name=name, key_hash=None)
                s.add(u)
                s.flush()
            return u

    def user_by_key(self, key: str) -> Optional[User]:
        with self.Session() as s:
            return s.scalar(select(User).where(User.key_hash == hash_key(key)))

    def users(self) -> list[User]:
        with self.Session() as s:
            return list(s.scalars(select(User).order_by(User.id)))

    # ------------------------------------------------------------------ jobs
    def submit(self, user_id: int, kind: str, scenario_json: str, scenario_hash: str,
               name: str = "") -> Job:
        with self.Session.begin() as s:
            j = _new_job(user_id, kind, scenario_json, scenario_hash, name)
            s.add(j)
        return j

    def get(self, job_id: str, user_id: Optional[int] = None, light: bool = False) -> Optional[Job]:
        """The job (``light``: without its scenario, for answers that do not show it)."""
        with self.Session() as s:
            j = s.get(Job, job_id, options=None if light else [_WITH_SCENARIO])
            if j is None or (user_id is not None and j.user_id != user_id):
                return None
            return j

    def admit(self, user_id: int, kind: str, scenario_json: str, scenario_hash: str, name: str = "", *,
              queue_limit: int, user_limit: int, dispatch: bool = False) -> Job:
        """Queue a job unless the queue (all users) or this user's share of it is full.

        Count and insert happen in one transaction that holds the admission lock (PostgreSQL:
        a transaction-scoped advisory lock; SQLite: ``BEGIN IMMEDIATE``, the database's write
        lock), so concurrent submissions can never overshoot a limit.

        ``dispatch``: the caller (the engine, :meth:`Engine.admit`) has room for the job now.
        When no other job waits for a dispatch (counted under the same lock), the job is
        inserted already dispatched, as :meth:`dispatch_next` would leave it (dispatch 1,
        engine key ``job-<id>-1``): one write transaction instead of two on every job's path.
        The returned job then has its ``engine_key``; otherwise it is None, and older queued
        jobs go first through :meth:`dispatch_next` as before.

        Raises
        ------
        QueueFull
            ``scope`` 'queue' (``queue_limit`` jobs queued in all) or 'user' (``user_limit``
            of this user's jobs queued).
        """
        # Core statements on one connection, not the ORM's unit of work: the admission is on
        # every job's path, and the session's flush (dependency sort, two INSERTs through the
        # mapper) and the counting statement rebuilt each call were most of its CPU
        name_ = self.engine.dialect.name
        with self.engine.connect() as c:
            if name_ == "sqlite":
                c.execute(text("BEGIN IMMEDIATE"))
            elif name_ == "postgresql":
                c.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _ADMISSION_LOCK})
            # the counts in one statement (the write lock is held meanwhile): all queued jobs,
            # this user's, and those still waiting for a dispatch (no engine key)
            n_all, n_user, n_ready = c.execute(_ADMISSION_COUNTS, {"uid": user_id}).one()
            n_all, n_user = int(n_all), int(n_user or 0)
            if n_all >= queue_limit:
                c.rollback()
                raise QueueFull("queue", queue_limit)
            if n_user >= user_limit:
                c.rollback()
                raise QueueFull("user", user_limit)
            row = _new_job_row(user_id, kind, scenario_hash, name)  # created_at under the lock, as the flush set it
            if dispatch and int(n_ready or 0) == 0:  # the oldest dispatchable job: dispatched as it is queued
                row.update(dispatches=1, engine_key=f"job-{row['id']}-1", message="dispatched to the engine")
            c.execute(Job.__table__.insert(), _columns(row))
            c.execute(JobScenario.__table__.insert(), {"job_id": row["id"], "text": scenario_json})
            c.commit()
        return Job(**row, scenario_row=JobScenario(job_id=row["id"], text=scenario_json))

    def list(self, user_id: Optional[int] = None, state: Optional[str] = None,
             kind: Optional[str] = None, limit: int = 100, offset: int = 0) -> list[Job]:
        q = select(Job)
        if user_id is not None:
            q = q.where(Job.user_id == user_id)
        if state:
            q = q.where(Job.state == state)
        if kind:
            q = q.where(Job.kind == kind)
        q = q.order_by(Job.created_at.desc(), Job.id).limit(limit).offset(offset)
        with self.Session() as s:
            return list(s.scalars(q))

    def cached(self, user_id: int, scenario_hash: str) -> Optional[Job]:
        with self.Session() as s:
            return s.scalar(select(Job).where(Job.user_id == user_id, Job.scenario_hash == scenario_hash,
                                              Job.state == "succeeded", Job.kind != "validation")
                            .order_by(Job.finished_at.desc()).limit(1))

    def latest(self, kind: str, states: Iterable[str], scenario_hash: Optional[str] = None) -> Optional[Job]:
        q = select(Job).where(Job.kind == kind, Job.state.in_(list(states)))
        if scenario_hash is not None:
            q = q.where(Job.scenario_hash == scenario_hash)
        with self.Session() as s:
            return s.scalar(q.order_by(Job.created_at.desc()).limit(1))

    def count(self, states: Iterable[str]) -> int:
        with self.Session() as s:
            return int(s.scalar(select(func.count()).select_from(Job).where(Job.state.in_(list(states)))))

    def request_cancel(self, job_id: str) -> Optional[Job]:
        """Cancel now if the engine never saw the job, else flag it for the engine."""
        now = utcnow()
        with self.Session.begin() as s:
            s.execute(update(Job).where(Job.id == job_id, Job.state.in_(["queued", "interrupted"]),
                                        Job.engine_key.is_(None))
                      .values(state="cancelled", cancel_requested=True, cancel_requested_at=now,
                              finished_at=now, message="cancelled before it started"))
            s.execute(update(Job).where(Job.id == job_id, Job.state.in_(["queued", "running"]),
                                        Job.cancel_requested.is_(False))
                      .values(cancel_requested=True, cancel_requested_at=now,
                              message="cancel requested"))
        return self.get(job_id, light=True)

    # -------------------------------------------------- engine side (dispatcher)
    def dispatch_next(self, n: int) -> list[tuple[str, str]]:
        """Give the ``n`` oldest dispatchable queued jobs their new deterministic engine key
        ``job-<id>-<n>`` (n = dispatch count) in one statement; returns (id, key), oldest first.

        One ``UPDATE ... RETURNING`` instead of a read and a write transaction per job (the
        dispatch is on every job's critical path); the outer conditions repeat the inner
        ones, so a row another writer moved on meanwhile (cancelled, dispatched by an engine
        that lost its lease) is left alone, as :meth:`mark_dispatched` does."""
        ready = (Job.state == "queued", Job.engine_key.is_(None), Job.cancel_requested.is_(False))
        with self.engine.connect() as c:
            # a plain read first: the engine asks on every wake and period, mostly of an empty
            # queue, and an UPDATE takes the write lock even when it matches nothing (SQLite:
            # a worker's claim or outcome then waits in the busy handler's back-off)
            if c.execute(select(Job.id).where(*ready).limit(1)).first() is None:
                return []
        oldest = select(Job.id).where(*ready).order_by(Job.created_at, Job.id).limit(n).scalar_subquery()
        key = "job-" + Job.id + "-" + cast(Job.dispatches + 1, String)
        with self.engine.begin() as c:  # a connection, not a Session: one statement, no objects
            rows = c.execute(update(Job).where(Job.id.in_(oldest), *ready)
                             .values(dispatches=Job.dispatches + 1, engine_key=key, message="dispatched to the engine")
                             .returning(Job.id, Job.engine_key, Job.created_at)).all()
        return [(r[0], r[1]) for r in sorted(rows, key=lambda r: (r[2], r[0]))]

    #: What the engine's periodic looks read of a job (rows with these attributes, not ORM
    #: objects: the engine asks several times a second, and loading Job objects was most of it).
    _ENGINE_COLUMNS = (Job.id, Job.engine_key, Job.state, Job.cancel_requested, Job.cancel_requested_at, Job.worker)

    def in_flight(self) -> list:
        """Jobs the engine holds (queued or running with an engine key): rows with ``id``,
        ``engine_key``, ``state``, ``cancel_requested``, ``cancel_requested_at``, ``worker``."""
        with self.engine.connect() as c:
            return list(c.execute(select(*self._ENGINE_COLUMNS).where(Job.engine_key.is_not(None),
                                                                      Job.state.in_(["queued", "running"]))))

    def mark_dispatched(self, job_id: str) -> Optional[str]:
        """Give the job a new deterministic engine key ``job-<id>-<n>``; None if it moved on."""
        with self.Session.begin() as s:
            _write_lock(s)
            j = s.get(Job, job_id, with_for_update=True)
            if j is None or j.state != "queued" or j.engine_key is not None or j.cancel_requested:
                return None
            j.dispatches += 1
            j.engine_key = f"job-{j.id}-{j.dispatches}"
            j.message = "dispatched to the engine"
            return j.engine_key

    def requeue_or_fail(self, job_id: str, key: Optional[str], reason: str, max_attempts: int,
                        final: bool = False) -> Optional[str]:
        """The engine lost the job: re-queue it, or fail it after ``max_attempts`` starts
        (``final``: fail it now, ``reason`` being its error: a retry cannot help)."""
        if key is not None and not self._held(job_id, key):
            return None  # over, or superseded: the usual case after a task that recorded its outcome
        with self.Session.begin() as s:
            _write_lock(s)
            j = s.get(Job, job_id, with_for_update=True)
            if j is None or j.state in TERMINAL or (key is not None and j.engine_key != key):
                return None
            now = utcnow()
            if j.cancel_requested:
                j.state, j.finished_at, j.message = "cancelled", now, f"cancelled ({reason})"
            elif final:
                j.state, j.finished_at = "failed", now
                j.error = j.message = reason
            elif j.attempts >= max_attempts:
                j.state, j.finished_at = "failed", now
                j.error = f"{reason}; gave up after {j.attempts} attempt(s)"
                j.message = j.error
            else:
                j.state, j.message = "queued", f"re-queued: {reason} (attempt {j.attempts} of {max_attempts} used)"
            j.engine_key = None
            return j.state

    def _held(self, job_id: str, key: str) -> bool:
        """Whether the job is not over and still under engine key ``key`` (a plain read of two
        columns, no write lock: once over or re-keyed, a job never returns to that key, so a
        False here is final; a True is checked again under the lock)."""
        with self.engine.connect() as c:
            row = c.execute(select(Job.state, Job.engine_key).where(Job.id == job_id)).first()
        return row is not None and row[0] not in TERMINAL and row[1] == key

    def force_finish(self, job_id: str, state: str, message: str) -> None:
        with self.Session.begin() as s:
            s.execute(update(Job).where(Job.id == job_id, Job.state.not_in(list(TERMINAL)))
                      .values(state=state, message=message, engine_key=None, finished_at=utcnow(),
                              error=message if state == "failed" else ""))

    def interrupt_all(self, message: str) -> int:
        """Shutdown: every job the engine holds becomes ``interrupted`` (re-queued at start).

        A running job gets the attempt back that the shutdown interrupted: ``attempts``
        counts the starts that ended because of the job or its worker, and
        ``max_attempts`` is about those, not about restarts of the service.
        """
        give_back = case((Job.state == "running", case((Job.attempts > 0, Job.attempts - 1), else_=0)),
                         else_=Job.attempts)
        with self.Session.begin() as s:
            r = s.execute(update(Job).where(Job.state.in_(["queued", "running"]), Job.engine_key.is_not(None))
                          .values(state="interrupted", engine_key=None, message=message, attempts=give_back))
            return r.rowcount

    def recover(self) -> int:
        """Takeover of the database (start, or a standby taking over): interrupted jobs and
        jobs the previous engine held go back to the queue; a job the previous engine left
        ``running`` (the service was killed) gets that attempt back, as on a shutdown."""
        give_back = case((Job.state == "running", case((Job.attempts > 0, Job.attempts - 1), else_=0)),
                         else_=Job.attempts)
        with self.Session.begin() as s:
            r = s.execute(update(Job).where(
                (Job.state == "interrupted") | (Job.state.in_(["queued", "running"]) & Job.engine_key.is_not(None)))
                .values(state="queued", engine_key=None, attempts=give_back,
                        message="re-queued after a restart of the service (the interrupted attempt does not count)"))
            return r.rowcount

    # ------------------------------------------------------------------ lease
    def lease(self) -> Optional[tuple[str, int]]:
        """(owner, beat) of the engine lease, or None when nobody holds it."""
        with self.Session() as s:
            row = s.get(EngineLease, "engine")
            return None if row is None else (row.owner, row.beat)

    def lease_claim(self, owner: str, seen: Optional[tuple[str, int]]) -> bool:
        """Take the lease: free (``seen`` None), or from a holder whose (owner, beat) is
        still ``seen`` (it stopped renewing). True if ``owner`` holds it now."""
        try:
            with self.Session.begin() as s:
                if seen is None:
                    s.add(EngineLease(name="engine", owner=owner, beat=0, acquired_at=utcnow()))
                    return True
                r = s.execute(update(EngineLease).where(EngineLease.name == "engine", EngineLease.owner == seen[0],
                                                        EngineLease.beat == seen[1])
                              .values(owner=owner, beat=seen[1] + 1, acquired_at=utcnow()))
                return r.rowcount == 1
        except IntegrityError:  # another engine inserted it first
            return False

    def lease_renew(self, owner: str) -> bool:
        """Renew the lease; False if ``owner`` no longer holds it (taken over)."""
        with self.Session.begin() as s:
            r = s.execute(update(EngineLease).where(EngineLease.name == "engine", EngineLease.owner == owner)
                          .values(beat=EngineLease.beat + 1))
            return r.rowcount == 1

    def lease_release(self, owner: str) -> None:
        with self.Session.begin() as s:
            s.execute(delete(EngineLease).where(EngineLease.name == "engine", EngineLease.owner == owner))

    def stale(self, timeout: float) -> list:
        """Running jobs whose heartbeat is older than ``timeout`` [s] (rows as :meth:`in_flight`)."""
        lim = utcnow() - timedelta(seconds=timeout)
        with self.engine.connect() as c:
            return list(c.execute(select(*self._ENGINE_COLUMNS).where(Job.state == "running", Job.engine_key.is_not(None),
                                                                      Job.heartbeat_at < lim)))

    # ----------------------------------------------------- worker side (task)
    def claim(self, job_id: str, key: str, worker: str, pid: int, max_attempts: int) -> Optional[Job]:
        """A worker starts the job: running, attempts += 1. None if the job is not ours to run."""
        with self.Session.begin() as s:
            _write_lock(s)
            j = s.get(Job, job_id, with_for_update=True)
            if j is None or j.engine_key != key or j.state not in ("queued", "running"):
                return None
            now = utcnow()
            if j.cancel_requested:
                j.state, j.finished_at, j.message, j.engine_key = "cancelled", now, "cancelled before it started", None
                return None
            if j.attempts >= max_attempts:
                j.state, j.finished_at, j.engine_key = "failed", now, None
                j.error = j.message = f"worker lost {j.attempts} time(s) while running the job; gave up after {j.attempts} attempt(s)"
                return None
            j.attempts += 1
            j.state, j.worker, j.worker_pid = "running", worker, pid
            j.started_at = j.started_at or now
            j.heartbeat_at = now
            j.message = f"started on {worker} (attempt {j.attempts})"
            # the task runs this scenario: read once here, from its own small table
            set_committed_value(j, "scenario_row", s.get(JobScenario, job_id))
            return j

    def beat(self, job_id: str, key: str, progress: Optional[float], message: Optional[str]) -> tuple[bool, bool]:
        """Heartbeat with progress. Returns (still_ours, cancel_requested).

        One statement (``UPDATE ... RETURNING``) on a plain connection, so the write lock
        (SQLite: the whole database's; PostgreSQL: the row's) is held from the UPDATE to the
        COMMIT only, not across an ORM session and a second SELECT: a worker process frozen
        (SIGSTOPped) while it holds the lock blocks every writer until it is killed, and the
        beat (every ``heartbeat_interval``) is a running worker's most frequent transaction."""
        vals = {"heartbeat_at": utcnow()}
        if progress is not None:
            vals["progress"] = float(min(max(progress, 0.0), 1.0))
        if message is not None:
            vals["message"] = message[:2000]
        with self.engine.begin() as c:
            row = c.execute(update(Job).where(Job.id == job_id, Job.engine_key == key, Job.state == "running")
                            .values(**vals).returning(Job.cancel_requested)).first()
        return (False, False) if row is None else (True, bool(row[0]))

    def finish(self, job_id: str, key: str, state: str, message: str = "", error: str = "",
               metrics: Optional[dict] = None, result_dir: Optional[str] = None) -> bool:
        vals = dict(state=state, message=message[:2000], error=error, finished_at=utcnow(), engine_key=None)
        if state == "succeeded":
            vals["progress"] = 1.0
        if metrics is not None:
            vals["metrics"] = {str(k): _finite_or_none(v) for k, v in metrics.items()}
        if result_dir is not None:
            vals["result_dir"] = result_dir
        with self.engine.begin() as c:  # a connection, not a Session: one statement, no objects
            r = c.execute(update(Job).where(Job.id == job_id, Job.engine_key == key, Job.state == "running")
                          .values(**vals))
            return r.rowcount == 1

    # ------------------------------------------------------------ measurements
    def add_measurement(self, m: Measurement) -> Measurement:
        with self.Session.begin() as s:
            s.add(m)
        return m

    def measurement(self, mid: str, user_id: Optional[int]) -> Optional[Measurement]:
        with self.Session() as s:
            m = s.get(Measurement, mid)
            if m is None or (user_id is not None and m.user_id != user_id):
                return None
            return m

    def measurements(self, user_id: int) -> list[Measurement]:
        with self.Session() as s:
            return list(s.scalars(select(Measurement).where(Measurement.user_id == user_id)
                                  .order_by(Measurement.created_at.desc())))

    def delete_measurement(self, mid: str) -> None:
        with self.Session.begin() as s:
            m = s.get(Measurement, mid)
            if m is not None:
                s.delete(m)


def _columns(row: dict) -> dict:
    """A row keyed by :class:`Job` attribute names, keyed by column names (for Core)."""
    return {Job.__mapper__.get_property(k).columns[0].name: v for k, v in row.items()}


def _new_job_row(user_id: int, kind: str, scenario_hash: str, name: str) -> dict:
    """Every column of a new queued job's row (:meth:`Store.admit` inserts it with Core and
    returns a :class:`Job` of the same values): the models' defaults, written out."""
    return dict(id=new_id(), user_id=user_id, name=name, kind=kind, state="queued", progress=0.0, message="queued",
                legacy_scenario_json="", scenario_hash=scenario_hash, created_at=utcnow(), started_at=None,
                finished_at=None, heartbeat_at=None, attempts=0, dispatches=0, engine_key=None, worker=None,
                worker_pid=None, cancel_requested=False, cancel_requested_at=None, error="", metrics={},
                result_dir=None)


def _new_job(user_id: int, kind: str, scenario_json: str, scenario_hash: str, name: str) -> Job:
    """A new queued job with its scenario, for the ORM's unit of work (:meth:`Store.submit`): the
    same row as the admission's (:func:`_new_job_row`, one place for a new job's columns)."""
    row = _new_job_row(user_id, kind, scenario_hash, name)
    return Job(**row, scenario_row=JobScenario(job_id=row["id"], text=scenario_json))


def _finite_or_none(v):
    """A metric as stored in the JSON column: finite float or null (JSON has no NaN)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def as_dt(x: Optional[datetime]) -> Optional[str]:
    return None if x is None else x.isoformat() + "Z"
