-- tube-dem run store, version 3: campaigns (issue 18). A campaign is one request that
-- made many runs (a sweep of parameters times seeds, optionally each followed by a
-- second-stage run on its result); its members are ordinary rows of `runs` that name
-- their campaign. A run waits in the queue while its sample run (runs.sample_run) has
-- not succeeded, and is failed when that run fails (server/campaigns.cpp): chaining is
-- a property of the queue, not of the executor.

CREATE TABLE campaigns (
  id          TEXT PRIMARY KEY,          -- 32 hex digits, random 128 bits (as run ids)
  seq         INTEGER NOT NULL UNIQUE,   -- submission order (newest first, paging)
  owner       TEXT NOT NULL,
  name        TEXT NOT NULL DEFAULT '',
  request     TEXT NOT NULL,             -- the request as submitted (JSON)
  parameters  TEXT NOT NULL,             -- JSON array of the varied JSON pointers, in request order
  seeds       TEXT NOT NULL,             -- JSON array of the seeds ([] = the base spec's own seed)
  kinds       TEXT NOT NULL,             -- JSON object: {"base": kind} or {"base": kind, "then": kind}
  created_at  TEXT NOT NULL,
  canceled_at TEXT                       -- set by POST /campaigns/{id}/cancel
);
CREATE INDEX campaigns_by_owner ON campaigns (owner, seq);

-- A member's campaign and its place in it: {"stage": "base"|"then", "index": k,
-- "point": {pointer: value, ...}, "seed": s} (JSON).
ALTER TABLE runs ADD COLUMN campaign TEXT REFERENCES campaigns (id);
ALTER TABLE runs ADD COLUMN campaign_member TEXT;
CREATE INDEX runs_by_campaign ON runs (campaign, seq);
CREATE INDEX runs_by_sample ON runs (sample_run);
