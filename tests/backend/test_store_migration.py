"""The job scenario's own table (issue 16) and the migration of a database written before it.

Before, the scenario (48 kB for the Solares preset) was a column of the job's row, and SQLite
rewrites a whole row on every ``UPDATE``: each of a job's state changes rewrote its scenario.
Reference for the old layout: the ``users`` and ``jobs`` tables exactly as the store created
them at commit 8ce68c8 (``Base.metadata.create_all`` of that version, dumped from SQLite)."""
from __future__ import annotations

import json
import sqlite3
from datetime import datetime

from backend.jobs.store import Store
from solvers.config import canonical_json
from solvers.presets import get_preset

OLD_SCHEMA = """
CREATE TABLE users (
    id INTEGER NOT NULL, name VARCHAR(100) NOT NULL, key_hash VARCHAR(64), created_at DATETIME NOT NULL,
    PRIMARY KEY (id), UNIQUE (name), UNIQUE (key_hash));
CREATE TABLE jobs (
    id VARCHAR(32) NOT NULL, user_id INTEGER NOT NULL, name VARCHAR(200) NOT NULL, kind VARCHAR(50) NOT NULL,
    state VARCHAR(20) NOT NULL, progress FLOAT NOT NULL, message TEXT NOT NULL, scenario_json TEXT NOT NULL,
    scenario_hash VARCHAR(64) NOT NULL, created_at DATETIME NOT NULL, started_at DATETIME, finished_at DATETIME,
    heartbeat_at DATETIME, attempts INTEGER NOT NULL, dispatches INTEGER NOT NULL, engine_key VARCHAR(64),
    worker VARCHAR(200), worker_pid INTEGER, cancel_requested BOOLEAN NOT NULL, cancel_requested_at DATETIME,
    error TEXT NOT NULL, metrics JSON NOT NULL, result_dir VARCHAR(300),
    PRIMARY KEY (id), FOREIGN KEY(user_id) REFERENCES users (id));
CREATE INDEX ix_jobs_user_id ON jobs (user_id);
CREATE INDEX ix_jobs_engine_key ON jobs (engine_key);
CREATE INDEX ix_jobs_kind ON jobs (kind);
CREATE INDEX ix_jobs_scenario_hash ON jobs (scenario_hash);
CREATE INDEX ix_jobs_user_hash ON jobs (user_id, scenario_hash, state);
CREATE INDEX ix_jobs_state ON jobs (state);
CREATE INDEX ix_jobs_created_at ON jobs (created_at);
"""


def _old_db(path) -> dict[str, str]:
    """An old-layout database with jobs in every kind of state; returns id -> stored scenario text."""
    solares = canonical_json(get_preset("solares-feve"))
    texts = {"a1succeeded": solares, "b2queued": solares.replace('"seed":0', '"seed":7'),
             "c3validation": json.dumps({"cases": ["pinned-pinned-beam"]}), "d4failed": "{}",
             "e5running": "{\"speed\": 20.0}"}
    states = {"a1succeeded": "succeeded", "b2queued": "queued", "c3validation": "succeeded", "d4failed": "failed",
              "e5running": "running"}
    c = sqlite3.connect(path)
    c.executescript(OLD_SCHEMA)
    c.execute("INSERT INTO users (id, name, key_hash, created_at) VALUES (1, 'alice', NULL, ?)", (datetime(2026, 1, 1),))
    for i, (jid, text) in enumerate(texts.items()):
        c.execute("INSERT INTO jobs VALUES (?, 1, ?, ?, ?, 0.5, 'msg', ?, ?, ?, NULL, NULL, NULL, 1, 1, ?, NULL, NULL, 0, "
                  "NULL, '', '{\"peak [m/s^2]\": 1.5}', ?)",
                  (jid, f"job {i}", "validation" if "validation" in jid else "receptance", states[jid], text,
                   f"hash{i}", datetime(2026, 1, 1, 0, i), "job-x-1" if jid == "e5running" else None,
                   f"results/{jid}" if states[jid] == "succeeded" else None))
    c.commit()
    c.close()
    return texts


def _rows(path) -> dict:
    c = sqlite3.connect(path)
    c.row_factory = sqlite3.Row
    out = {r["id"]: {k: r[k] for k in r.keys() if k != "scenario_json"} for r in c.execute("SELECT * FROM jobs")}
    c.close()
    return out


def test_an_old_database_is_migrated_and_every_job_reads_as_before(tmp_path):
    path = tmp_path / "old.db"
    texts = _old_db(path)
    before = _rows(path)
    store = Store(f"sqlite:///{path}")
    for jid, text in texts.items():  # every job, byte for byte
        assert store.get(jid).scenario_json == text
    assert _rows(path) == before  # nothing else in the rows moved
    c = sqlite3.connect(path)
    assert c.execute("SELECT count(*) FROM jobs WHERE scenario_json <> ''").fetchone()[0] == 0
    assert dict(c.execute("SELECT job_id, text FROM job_scenarios")) == texts
    c.close()
    assert [j.id for j in store.list(1)] == sorted(texts, reverse=True)  # listings as before
    assert store.cached(1, "hash0").id == "a1succeeded"
    assert store.migrate() == 0  # idempotent: a second start moves nothing
    assert Store(f"sqlite:///{path}").get("b2queued").scenario_json == texts["b2queued"]


def test_a_migrated_queued_job_is_claimed_with_its_scenario(tmp_path):
    path = tmp_path / "old.db"
    texts = _old_db(path)
    store = Store(f"sqlite:///{path}")
    key = store.mark_dispatched("b2queued")
    job = store.claim("b2queued", key, "worker-1", 1, max_attempts=3)
    assert job is not None and job.state == "running" and job.scenario_json == texts["b2queued"]


def test_state_changes_do_not_rewrite_the_scenario(tmp_path):
    """The job's row holds no scenario; the scenario's row is written once, at submission."""
    path = tmp_path / "new.db"
    store = Store(f"sqlite:///{path}")
    user, _ = store.add_user("alice")
    text = canonical_json(get_preset("solares-feve"))
    job = store.admit(user.id, "receptance", text, "h", queue_limit=10, user_limit=10)
    assert job.scenario_json == text  # the submitted job as returned
    key = store.mark_dispatched(job.id)
    assert store.claim(job.id, key, "w", 1, 3).scenario_json == text
    store.beat(job.id, key, 0.5, "half")
    store.finish(job.id, key, "succeeded", "done", metrics={"x [-]": 1.0}, result_dir="results/x")
    c = sqlite3.connect(path)
    assert c.execute("SELECT length(scenario_json) FROM jobs").fetchall() == [(0,)]
    assert c.execute("SELECT text FROM job_scenarios").fetchall() == [(text,)]
    c.close()
    light = store.get(job.id, light=True)
    assert light.state == "succeeded" and store.get(job.id).scenario_json == text
