"""The lock of a sweep's results folder: one writer at a time, a dead writer's lock is free."""

import multiprocessing
import os
import subprocess
import sys

import pytest

from pneumo_fmu.studies.sweep_store import LOCK_FILE, ResultStore


def _open(folder):
    store = ResultStore(folder, schema=None)
    store.open({"spec": {}})
    return store


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path):
    first = _open(tmp_path)
    try:
        with pytest.raises(FileExistsError, match=rf"another sweep \(pid {os.getpid()}\)"):
            _open(tmp_path)
    finally:
        first.close()
    _open(tmp_path).close()  # free again once closed


def test_a_lock_file_whose_pid_is_not_written_yet_still_holds(tmp_path):
    # the moment between creating the lock file and writing the pid into it: the file is
    # empty, and its holder is alive
    first = _open(tmp_path)
    try:
        (tmp_path / LOCK_FILE).write_text("")
        with pytest.raises(FileExistsError, match="another sweep is writing"):
            _open(tmp_path)
    finally:
        first.close()


def test_the_lock_of_a_dead_writer_is_free(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    (tmp_path / LOCK_FILE).write_text(dead.stdout.strip())
    _open(tmp_path).close()


def _contend(folder, barrier, holders, hold_s):
    barrier.wait()
    try:
        store = _open(folder)
    except FileExistsError:
        return
    with holders.get_lock():
        holders.value += 1
    try:
        multiprocessing.Event().wait(hold_s)
    finally:
        store.close()


@pytest.mark.slow
@pytest.mark.parametrize("stale", ["dead pid", "empty"])
def test_contending_writers_from_a_stale_lock_get_one_holder(tmp_path, stale):
    ctx = multiprocessing.get_context("fork")
    for round_ in range(8):
        folder = tmp_path / f"r{round_}"
        folder.mkdir()
        (folder / LOCK_FILE).write_text("999999999" if stale == "dead pid" else "")
        barrier, holders = ctx.Barrier(4), ctx.Value("i", 0)
        procs = [ctx.Process(target=_contend, args=(folder, barrier, holders, 0.3))
                 for _ in range(4)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(30)
        assert [p.exitcode for p in procs] == [0] * 4
        assert holders.value == 1, f"round {round_}: {holders.value} holders"
