-- tube-dem run store, version 1 (server/store.cpp applies the files of this folder
-- in name order, each in one transaction, and counts them in PRAGMA user_version).
-- Times are RFC 3339 UTC text. Column names of history are the contract names of
-- DESIGN.md section 7; a row's values are kept as one JSON array in the run's
-- column order (runs.history_columns), so any subset is one json_extract per column.

CREATE TABLE runs (
  id              TEXT PRIMARY KEY,          -- 32 hex digits, random 128 bits
  seq             INTEGER NOT NULL UNIQUE,   -- submission order (newest first, paging)
  owner           TEXT NOT NULL,             -- token name, or 'local' without tokens
  kind            TEXT NOT NULL,
  name            TEXT NOT NULL DEFAULT '',
  state           TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'canceled')),
  spec            TEXT NOT NULL,             -- the spec with every default applied (JSON)
  engine_spec     TEXT NOT NULL,             -- what the child gets (sample run -> file)
  sample_run      TEXT,                      -- oedometer: the deposition run it reads
  threads         INTEGER NOT NULL,          -- OMP_NUM_THREADS of the child
  created_at      TEXT NOT NULL,
  started_at      TEXT,
  finished_at     TEXT,
  progress        REAL NOT NULL DEFAULT 0,   -- 0..1
  progress_detail TEXT,                      -- last progress record (JSON)
  history_columns TEXT NOT NULL DEFAULT '[]',-- JSON array of column names
  summary         TEXT,                      -- JSON
  error           TEXT,
  exit_status     INTEGER,                   -- exit code, or 128 + signal
  resume          INTEGER NOT NULL DEFAULT 0,-- 1: the next start continues from the checkpoint
  attempts        INTEGER NOT NULL DEFAULT 0 -- child starts so far
);
CREATE INDEX runs_by_state ON runs (state, seq);
CREATE INDEX runs_by_owner ON runs (owner, seq);

CREATE TABLE history (
  run_id  TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  n       INTEGER NOT NULL,   -- row number within the run, from 0
  step    INTEGER NOT NULL,
  data    TEXT NOT NULL,      -- JSON array, runs.history_columns order
  PRIMARY KEY (run_id, n)
) WITHOUT ROWID;

CREATE TABLE events (
  run_id  TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  n       INTEGER NOT NULL,
  step    INTEGER NOT NULL,
  data    TEXT NOT NULL,      -- the child's event record (JSON)
  PRIMARY KEY (run_id, n)
) WITHOUT ROWID;

CREATE TABLE tokens (
  name        TEXT PRIMARY KEY,
  hash        TEXT NOT NULL UNIQUE,   -- SHA-256 of the token, hex; the token itself is never stored
  admin       INTEGER NOT NULL DEFAULT 0,
  created_at  TEXT NOT NULL
);
