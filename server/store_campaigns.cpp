// The campaign part of the run store (store.hpp; the schema is
// schemas/migrations/003_campaigns.sql): a campaign and its members are written in
// one transaction, so a crash leaves the whole campaign queued or nothing of it. The
// reads (the GET routes) go through the pool of read-only connections, as the runs' do.
#include <string>

#include "store.hpp"

namespace tube::server {

namespace {

constexpr const char* kCampaignColumns =
    "id, seq, owner, name, request, parameters, seeds, kinds, created_at, canceled_at";

CampaignRecord read_campaign(Stmt& s) {
  CampaignRecord c;
  c.id = s.text(0);
  c.seq = s.i64(1);
  c.owner = s.text(2);
  c.name = s.text(3);
  c.request = s.text(4);
  c.parameters = s.text(5);
  c.seeds = s.text(6);
  c.kinds = s.text(7);
  c.created_at = s.text(8);
  c.canceled_at = s.opt_text(9);
  return c;
}

// The first line of a run's error, shortened: what a chained run says about its sample.
std::string first_line(const std::string& text, std::size_t max = 300) {
  std::string line = text.substr(0, text.find('\n'));
  if (line.size() > max) line = line.substr(0, max) + "...";
  return line;
}

}  // namespace

bool Store::insert_campaign(CampaignRecord& c, std::vector<RunRecord>& members, std::int64_t max_unfinished) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  {
    // Inside the transaction (BEGIN IMMEDIATE): two campaigns submitted at once
    // cannot both squeeze under the limit.
    Stmt s(db_, "SELECT COUNT(*) FROM runs WHERE owner = ? AND state IN ('queued', 'running')");
    s.bind(1, c.owner);
    s.step();
    if (s.i64(0) + static_cast<std::int64_t>(members.size()) > max_unfinished) return false;
  }
  {
    Stmt s(db_, "SELECT COALESCE(MAX(seq), 0) + 1 FROM campaigns");
    s.step();
    c.seq = s.i64(0);
  }
  Stmt s(db_,
         "INSERT INTO campaigns (id, seq, owner, name, request, parameters, seeds, kinds, created_at) "
         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, c.id).bind(2, c.seq).bind(3, c.owner).bind(4, c.name).bind(5, c.request);
  s.bind(6, c.parameters).bind(7, c.seeds).bind(8, c.kinds).bind(9, c.created_at);
  s.run();
  for (RunRecord& r : members) insert_run_locked(r);
  tx.commit();
  return true;
}

std::optional<CampaignRecord> Store::get_campaign(const std::string& id) {
  auto rd = reader();
  Stmt s(rd.db(), (std::string("SELECT ") + kCampaignColumns + " FROM campaigns WHERE id = ?").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_campaign(s);
}

std::vector<CampaignRecord> Store::list_campaigns(const std::optional<std::string>& owner, int limit,
                                                  std::optional<std::int64_t> before_seq) {
  auto rd = reader();
  Stmt s(rd.db(), (std::string("SELECT ") + kCampaignColumns +
               " FROM campaigns WHERE (?1 IS NULL OR owner = ?1) AND (?2 IS NULL OR seq < ?2) "
               "ORDER BY seq DESC LIMIT ?3")
                  .c_str());
  s.bind(1, owner);
  if (before_seq) s.bind(2, *before_seq); else s.bind_null(2);
  s.bind(3, static_cast<std::int64_t>(limit) + 1);
  std::vector<CampaignRecord> out;
  while (s.step()) out.push_back(read_campaign(s));
  return out;
}

std::vector<RunRecord> Store::campaign_runs(const std::string& campaign_id) {
  auto rd = reader();
  Stmt s(rd.db(), (std::string("SELECT ") + run_columns() + " FROM runs WHERE campaign = ? ORDER BY seq").c_str());
  s.bind(1, campaign_id);
  std::vector<RunRecord> out;
  while (s.step()) out.push_back(read_run(s));
  return out;
}

void Store::mark_campaign_canceled(const std::string& id, const std::string& now) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "UPDATE campaigns SET canceled_at = COALESCE(canceled_at, ?) WHERE id = ?");
  s.bind(1, now).bind(2, id);
  s.run();
}

bool Store::delete_campaign(const std::string& id) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  {
    Stmt s(db_, "SELECT COUNT(*) FROM runs WHERE campaign = ? AND state IN ('queued', 'running')");
    s.bind(1, id);
    s.step();
    if (s.i64(0) > 0) return false;
  }
  {
    // Second-stage members first: nothing may point at a deleted run.
    Stmt d(db_, "DELETE FROM runs WHERE campaign = ? AND sample_run IN (SELECT id FROM runs WHERE campaign = ?)");
    d.bind(1, id).bind(2, id);
    d.run();
  }
  {
    Stmt d(db_, "DELETE FROM runs WHERE campaign = ?");
    d.bind(1, id);
    d.run();
  }
  Stmt d(db_, "DELETE FROM campaigns WHERE id = ?");
  d.bind(1, id);
  d.run();
  const bool gone = d.changes() > 0;
  tx.commit();
  return gone;
}

std::vector<std::string> Store::fail_runs_without_sample(const std::string& now) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  struct Orphan {
    std::string id, sample;
    std::optional<std::string> state, error;
  };
  std::vector<Orphan> orphans;
  {
    Stmt s(db_,
           "SELECT r.id, r.sample_run, p.state, p.error FROM runs r LEFT JOIN runs p ON p.id = r.sample_run "
           "WHERE r.state = 'queued' AND r.sample_run IS NOT NULL "
           "AND (p.id IS NULL OR p.state IN ('failed', 'canceled')) ORDER BY r.seq");
    while (s.step()) orphans.push_back({s.text(0), s.text(1), s.opt_text(2), s.opt_text(3)});
  }
  std::vector<std::string> out;
  Stmt u(db_, "UPDATE runs SET state = 'failed', finished_at = ?, error = ? WHERE id = ? AND state = 'queued'");
  for (const Orphan& o : orphans) {
    std::string why;
    if (!o.state)
      why = "sample run " + o.sample + " no longer exists";
    else if (*o.state == "canceled")
      why = "sample run " + o.sample + " was canceled" + (o.error ? ": " + first_line(*o.error) : "");
    else
      why = "sample run " + o.sample + " failed" + (o.error ? ": " + first_line(*o.error) : "");
    u.bind(1, now).bind(2, why).bind(3, o.id);
    u.run();
    u.reset();
    out.push_back(o.id);
  }
  tx.commit();
  return out;
}

}  // namespace tube::server
