"""The job store's read-modify-write transactions against a concurrent writer (SQLite).

CI found a job left ``running`` forever after a cancel: the engine cancelled the dispatched
job between the worker's read of the row and its write of ``running``, and the stale write
won. Here the engine's cancel is injected exactly there, from another thread."""
from __future__ import annotations

import threading

import pytest
import sqlalchemy.orm
from sqlalchemy import select

from backend.jobs.store import Store


def test_a_cancel_between_a_claims_read_and_write_is_not_overwritten(tmp_path, monkeypatch):
    store = Store(f"sqlite:///{tmp_path / 'race.db'}")
    user, _ = store.add_user("alice")
    job = store.submit(user.id, "passage", "{}", "h")
    key = store.mark_dispatched(job.id)
    assert key

    real_get = sqlalchemy.orm.Session.get
    engine_cancel = threading.Thread(
        target=store.force_finish, args=(job.id, "cancelled", "cancelled before it started"))

    def get_then_cancel(self, *a, **k):
        row = real_get(self, *a, **k)
        if not engine_cancel.is_alive() and engine_cancel.ident is None:
            engine_cancel.start()  # the engine's cancel lands after the worker's read...
            engine_cancel.join(0.5)  # ...and before its write (unless the read holds the lock)
        return row

    monkeypatch.setattr(sqlalchemy.orm.Session, "get", get_then_cancel)
    claimed = store.claim(job.id, key, "worker-1", 1, max_attempts=3)
    monkeypatch.undo()
    engine_cancel.join(10)
    final = store.get(job.id)
    # either order is fine, but the job must end cancelled: never running without an engine key
    assert final.state == "cancelled", (final.state, final.engine_key, claimed is not None)


def test_a_cancel_between_a_requeues_read_and_write_is_not_overwritten(tmp_path, monkeypatch):
    store = Store(f"sqlite:///{tmp_path / 'race.db'}")
    user, _ = store.add_user("alice")
    job = store.submit(user.id, "passage", "{}", "h")
    key = store.mark_dispatched(job.id)
    assert store.claim(job.id, key, "worker-1", 1, max_attempts=3) is not None

    real_get = sqlalchemy.orm.Session.get
    engine_cancel = threading.Thread(target=store.force_finish, args=(job.id, "cancelled", "cancelled by the user"))

    def get_then_cancel(self, *a, **k):
        row = real_get(self, *a, **k)
        if engine_cancel.ident is None:
            engine_cancel.start()
            engine_cancel.join(0.5)
        return row

    monkeypatch.setattr(sqlalchemy.orm.Session, "get", get_then_cancel)
    store.requeue_or_fail(job.id, key, "the worker running the job died", max_attempts=3)
    monkeypatch.undo()
    engine_cancel.join(10)
    assert store.get(job.id).state == "cancelled"  # not resurrected as queued


def test_an_admission_with_room_dispatches_only_the_oldest_waiting_job(tmp_path):
    """``Store.admit(dispatch=True)`` (the submit's one write transaction, issue 16) inserts the
    job already dispatched only when no other job waits for a dispatch: the row is then what
    ``dispatch_next`` would have left. With an older job waiting, the new one is queued as
    before and the order of the dispatch stays oldest first."""
    store = Store(f"sqlite:///{tmp_path / 'admit.db'}")
    user, _ = store.add_user("alice")
    a = store.admit(user.id, "receptance", "{}", "ha", queue_limit=10, user_limit=10, dispatch=True)
    assert a.engine_key == f"job-{a.id}-1"
    row = store.get(a.id)
    assert (row.state, row.engine_key, row.dispatches, row.message) == \
        ("queued", f"job-{a.id}-1", 1, "dispatched to the engine")
    assert store.dispatch_next(5) == []  # nothing left to dispatch
    # the engine had no room: queued, not dispatched
    b = store.admit(user.id, "receptance", "{}", "hb", queue_limit=10, user_limit=10)
    assert b.engine_key is None and store.get(b.id).dispatches == 0
    # room now, but b waits longer: c is queued behind it, and both go oldest first
    c = store.admit(user.id, "receptance", "{}", "hc", queue_limit=10, user_limit=10, dispatch=True)
    assert c.engine_key is None and store.get(c.id).dispatches == 0
    assert store.dispatch_next(5) == [(b.id, f"job-{b.id}-1"), (c.id, f"job-{c.id}-1")]
    # a queued job whose cancel was requested does not wait for a dispatch
    d = store.admit(user.id, "receptance", "{}", "hd", queue_limit=10, user_limit=10)
    store.request_cancel(d.id)
    e = store.admit(user.id, "receptance", "{}", "he", queue_limit=10, user_limit=10, dispatch=True)
    assert store.get(d.id).state == "cancelled"
    assert e.engine_key == f"job-{e.id}-1"
    # the limits count dispatched-but-not-started jobs as queued, as before
    try:
        store.admit(user.id, "receptance", "{}", "hf", queue_limit=10, user_limit=4, dispatch=True)
    except Exception as exc:
        assert type(exc).__name__ == "QueueFull" and exc.scope == "user"
    else:
        raise AssertionError("the user's share (4 queued: a, b, c, e) was not enforced")


@pytest.mark.parametrize("db", ["sqlite", "postgresql"])
def test_an_admitted_job_is_returned_as_it_is_stored(db, tmp_path, request):
    """``Store.admit`` inserts with Core statements and returns a :class:`Job` built from the
    same values (issue 16: the ORM flush was most of the admission's CPU). Every column of the
    returned job equals the row read back, dispatched or not, and the scenario is stored byte
    for byte: a column added to the model without a value in the admission's row fails here."""
    from backend.jobs.models import Job
    url = f"sqlite:///{tmp_path / 'admit.db'}" if db == "sqlite" else request.getfixturevalue("fresh_pg")
    store = Store(url)
    user = store.ensure_user(f"admit-{db}")
    text = '{"name":"ü \\u00e9","x":[1.5,2.5e-05]}'
    for dispatch in (True, False):
        j = store.admit(user.id, "receptance", text, f"h{dispatch}", "label", queue_limit=10, user_limit=10,
                        dispatch=dispatch)
        row = store.get(j.id)
        for attr in Job.__mapper__.column_attrs:
            if attr.key == "legacy_scenario_json":
                continue  # deferred, never read from a job (kept empty)
            assert getattr(j, attr.key) == getattr(row, attr.key), (dispatch, attr.key)
        assert row.scenario_json == j.scenario_json == text
        assert (j.engine_key is not None) == dispatch
    with store.engine.connect() as c:
        legacy = c.execute(select(Job.__table__.c.scenario_json)).scalars().all()
    assert legacy == ["", ""]  # the old column stays empty (Store.migrate's contract)
