-- tube-dem run store, version 2: runs started by a launcher other than the server's
-- own child processes (dem-server --launcher slurm, server/slurm_launcher.cpp).

-- 'local' or 'slurm': what started the run's last attempt (NULL: none yet).
ALTER TABLE runs ADD COLUMN launcher TEXT;
-- The Slurm job of the run's current (or last) attempt; a queued or running run
-- with a job is followed through Slurm, also by a restarted server.
ALTER TABLE runs ADD COLUMN slurm_job_id TEXT;
-- Why a queued run waits, in its launcher's words (Slurm's reason: Priority,
-- Resources, ...); NULL when it waits for nothing but its turn.
ALTER TABLE runs ADD COLUMN queue_reason TEXT;
-- 1: a user asked to cancel it while its job ran (kept across server restarts).
ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
-- The current attempt's NDJSON file: bytes of it stored, and the history and event
-- records among them (a restarted server reads on from there).
ALTER TABLE runs ADD COLUMN output_offset INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN output_records INTEGER NOT NULL DEFAULT 0;

UPDATE runs SET launcher = 'local' WHERE attempts > 0;
CREATE INDEX runs_by_slurm_job ON runs (slurm_job_id) WHERE slurm_job_id IS NOT NULL;
