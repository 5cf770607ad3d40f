// The units and meanings of history columns and summary fields: the contract file
// schemas/quantities.json, as the server serves it (GET /quantities). Plots, the
// summary table and the CSV headers all take their units from it, so the page says
// what the CSV says.

import { getJson } from './api.js';

let cached = null;

// The contract ({history, history_patterns, summary}), fetched once per page load.
export function loadQuantities() {
  if (!cached) cached = getJson('/quantities').catch((e) => { cached = null; throw e; });
  return cached;
}

// "wall_<name>_fx" matches wall_floor_fx; "<i>" only digits.
function matches(pattern, name) {
  const re = new RegExp(`^${pattern.replace(/[.*+?^${}()|[\]\\]/g, '\\$&').replace(/<i>/g, '[0-9]+').replace(/<[a-z]+>/g, '.+')}$`);
  return re.test(name);
}

// The entry of a history column ({unit, description}), or null.
export function historyQuantity(q, name) {
  if (!q) return null;
  if (q.history?.[name]) return q.history[name];
  for (const [p, v] of Object.entries(q.history_patterns || {})) if (matches(p, name)) return v;
  return null;
}

// The entry of a summary field ({unit, group, description}), or null.
export function summaryQuantity(q, name) {
  return q?.summary?.[name] || null;
}

// " [Pa]" for a unit, "" for none (text, groups) and "" for unknown columns.
export function unitSuffix(unit) {
  return unit ? ` [${unit}]` : '';
}

let kindsCached = null;

// The run kinds with their history columns and units (GET /run-kinds: the engine's
// table), fetched once per page load.
export function loadRunKinds() {
  if (!kindsCached) kindsCached = getJson('/run-kinds').catch((e) => { kindsCached = null; throw e; });
  return kindsCached;
}

// The names of the history columns the engine writes for `kind` (before its
// spec-dependent ones, a scene's walls and driven bodies); [] for an unknown kind.
export function kindColumns(runKinds, kind) {
  const k = runKinds?.run_kinds?.find((x) => x.kind === kind);
  return k ? k.history_columns.map((c) => c.name) : [];
}
