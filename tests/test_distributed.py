"""The distributed build (dask) and the synthetic library: the same bytes as the local build,
workers dying mid-build, builds that cannot finish; mirrored and retimed clips."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import CMU, DATA, library_clips, needs_library, run_cli
from posefield.build import build_database
from posefield.synthetic import make_library, mirror, mirror_partners, retime

distributed = pytest.importorskip("distributed")
import cloudpickle  # noqa: E402  (comes with distributed)
import dask  # noqa: E402

from posefield.distributed import DistributedBuildError  # noqa: E402

# The plugins below run on the workers, which cannot import this file: ship them by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


class KillOnMap(distributed.WorkerPlugin):
    """Kills its own worker process (SIGKILL: no goodbye to the scheduler) when a map task starts
    after `after` map tasks finished there; only once over the cluster when `marker` is given."""

    def __init__(self, after: int, marker: str | None):
        self.after, self.marker = after, marker

    def setup(self, worker):
        self.done = 0

    def transition(self, key, start, finish, **kwargs):
        if not str(key).startswith("posefield-map-"):
            return
        if finish == "memory":
            self.done += 1
        elif finish == "executing" and self.done >= self.after:
            if self.marker is not None:
                if os.path.exists(self.marker):
                    return
                Path(self.marker).write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)


def _cluster(allowed_failures: int):
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}):
        return distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
        )


@pytest.fixture(scope="module")
def subset():
    """40 clips of both datasets."""
    return library_clips()[::22][:40]


@pytest.fixture(scope="module")
def local_bytes(subset, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "local.pfdb"
    build_database(subset, out, progress=False)
    return out.read_bytes()


@needs_library
def test_dask_build_is_byte_identical(subset, local_bytes, tmp_path):
    out = tmp_path / "dask.pfdb"
    report = build_database(subset, out, n_workers=2, engine="dask", progress=False)
    assert out.read_bytes() == local_bytes
    assert report["workers"] == 2 and report["clips"] == len(subset) and report["bytes"] == len(local_bytes)


@needs_library
@pytest.mark.skipif(not CMU.exists(), reason="../shared/motion/cmu-cc not found")
def test_a_library_of_two_rigs_builds_the_same_bytes(subset, tmp_path):
    """Cells sample and cluster each rig apart: the shuffle's merges and the reduce on the
    workers keep the rigs apart as the local build does."""
    clips = [*subset[:12], *sorted(CMU.glob("005_0[12].bvh"))]
    local, dask_file = tmp_path / "local.pfdb", tmp_path / "dask.pfdb"
    build_database(clips, local, progress=False)
    report = build_database(clips, dask_file, n_workers=2, engine="dask", progress=False)
    assert len(report["rigs"]) == 2
    assert dask_file.read_bytes() == local.read_bytes()


@needs_library
def test_a_worker_killed_mid_build_changes_nothing(subset, local_bytes, tmp_path):
    marker = tmp_path / "killed"
    with _cluster(allowed_failures=3) as cluster, distributed.Client(cluster) as client:
        # After three map tasks there: with two workers and eight map tasks one worker always gets
        # that far, and results it held are lost and computed again elsewhere.
        client.register_plugin(KillOnMap(after=3, marker=str(marker)), name="kill-once")
        pids = set(client.run(os.getpid).values())
        out = tmp_path / "dask.pfdb"
        build_database(subset, out, scheduler=cluster.scheduler_address, engine="dask", progress=False)
        assert marker.exists() and int(marker.read_text()) in pids, "a worker was killed mid-build"
        assert out.read_bytes() == local_bytes
        client.wait_for_workers(2, timeout=30)  # the nanny restarted it


@needs_library
def test_workers_dying_more_than_allowed_fail_with_one_line(subset, tmp_path):
    out = tmp_path / "dask.pfdb"
    with _cluster(allowed_failures=0) as cluster, distributed.Client(cluster) as client:
        client.register_plugin(KillOnMap(after=0, marker=None), name="kill-always")
        with pytest.raises(DistributedBuildError) as e:
            build_database(subset, out, scheduler=cluster.scheduler_address, engine="dask", progress=False)
        # Let the nannies finish restarting their workers before the cluster closes: closing one
        # mid-restart fails in dask's teardown ("can only join a started process"), a flaky error.
        client.unregister_worker_plugin("kill-always")
        client.wait_for_workers(2, timeout=60)
    message = str(e.value)
    assert "\n" not in message and "workers died running the map of" in message and "allowed-failures = 0" in message
    assert isinstance(e.value, posefield.PosefieldError)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_no_scheduler_fails_with_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "dask.pfdb"
    with pytest.raises(
        DistributedBuildError, match=r"^cannot reach the dask scheduler at tcp://127\.0\.0\.1:9 within 1 s$"
    ) as e:
        build_database(
            [DATA / "arm_yup_cm.bvh"], out, scheduler="tcp://127.0.0.1:9", timeout_s=1, engine="dask", progress=False
        )
    assert "\n" not in str(e.value)
    assert not out.exists()


def test_cli_engine_dask_writes_the_local_file(tmp_path):
    local, dask_file = tmp_path / "local.pfdb", tmp_path / "dask.pfdb"
    clip = str(DATA / "arm_yup_cm.bvh")
    assert run_cli("build", clip, "-o", str(local)).returncode == 0
    r = run_cli("build", clip, "-o", str(dask_file), "--engine", "dask", "--json")
    assert r.returncode == 0, r.stderr
    assert dask_file.read_bytes() == local.read_bytes()
    r = run_cli("build", clip, "-o", str(tmp_path / "x.pfdb"), "--scheduler", "tcp://127.0.0.1:9")
    assert (
        r.returncode == 1 and r.stderr.strip() == "posefield build: a scheduler needs the dask engine (--engine dask)"
    )


# ---- the synthetic library --------------------------------------------------------------------


def _clip() -> Path:
    clips = library_clips()
    return clips[0] if clips else DATA / "arm_yup_cm.bvh"


def test_a_mirrored_clip_is_a_valid_clip_of_the_same_rig(tmp_path):
    motion = posefield.load_motion(_clip())
    path = tmp_path / "mirrored.bvh"
    mirror(motion).save_bvh(path)
    back = posefield.load_motion(path)
    assert back.skeleton.rig_id == motion.skeleton.rig_id and back.num_frames == motion.num_frames
    assert back.skeleton.roles == motion.skeleton.roles
    # World positions: the partner's, reflected across the world's x = 0 plane.
    partners = mirror_partners(motion.skeleton.names)
    assert partners != list(range(len(partners)))
    expected = motion.world_positions()[:, partners] * [-1, 1, 1]
    np.testing.assert_allclose(back.world_positions(), expected, atol=1e-6)


def test_mirroring_twice_gives_back_the_clip():
    motion = posefield.load_motion(_clip())
    twice = mirror(mirror(motion))
    # The same rotations (a quaternion and its negative are one rotation).
    dot = np.abs(np.sum(twice.rotations * motion.rotations, axis=-1))
    np.testing.assert_allclose(dot, 1.0, atol=1e-6)
    np.testing.assert_allclose(twice.translations, motion.translations, atol=1e-6)
    np.testing.assert_allclose(twice.world_positions(), motion.world_positions(), atol=1e-6)


def test_retiming_keeps_the_ends_and_changes_the_length():
    motion = posefield.load_motion(_clip())
    fast = retime(motion, 1.25)
    assert fast.num_frames == round((motion.num_frames - 1) / 1.25) + 1
    np.testing.assert_allclose(fast.world_positions()[0], motion.world_positions()[0], atol=1e-9)
    np.testing.assert_allclose(retime(motion, 1.0).rotations, motion.rotations, atol=1e-12)


def test_make_library_is_deterministic_and_of_one_rig(tmp_path):
    source = [_clip()]
    a = make_library(source, tmp_path / "a", factor=3, seed=5)
    b = make_library(source, tmp_path / "b", factor=3, seed=5)
    assert [p.name for p in a] == [p.name for p in b] and len(a) == 3
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]
    n = posefield.load_motion(source[0]).num_frames
    rigs = set()
    for p in a:
        m = posefield.load_motion(p)
        rigs.add(m.skeleton.rig_id)
        assert (n - 1) / 1.25 <= m.num_frames - 1 <= (n - 1) / 0.8 + 1
    assert len(rigs) == 1 and len({p.read_bytes() for p in a}) == 3
