// Backup and restore of a data folder, while its server runs.
//
// `dem-server backup --data DIR OUT` writes the new folder OUT (complete or absent:
// it is built as OUT.partial-<pid> and renamed), in three steps:
//  1. every run folder's files are copied (result.h5, result.xdmf, log, spec.json,
//     checkpoint; files being written are skipped: the engine and the server write
//     by temporary name and rename, so a name always holds a whole file);
//  2. the database is copied with SQLite's online backup API: one read transaction,
//     a snapshot of one moment that does not stop the server's writes;
//  3. the snapshot decides: a run that finished after step 1 gets its files again
//     (they no longer change), a folder whose run the snapshot does not hold goes,
//     and a finished run whose files were deleted meanwhile leaves the snapshot.
// The files of a run still running are those of step 1, older than the snapshot:
// its checkpoint precedes the history rows the snapshot holds, so a server started
// on the copy resumes it from there and replays, never skips, history rows.
//
// `dem-server restore BACKUP --data DIR` copies a backup into DIR (new or empty,
// and locked while it is filled); a server started there has the same runs,
// history, files and tokens. A backup folder is itself a valid data folder; restore
// keeps it untouched for the next time.
#pragma once

#include <string>
#include <vector>

namespace tube::server {

// args without the command word; return the exit code.
int backup_command(const std::vector<std::string>& args);
int restore_command(const std::vector<std::string>& args);

}  // namespace tube::server
