// The web page of dem-server (issue 6) and the JSON it needs beyond DESIGN.md
// section 6, registered into HttpApi's route table by add_web_routes():
//
//   GET /                         index.html of the web root (no token needed: the page
//   GET /static/<path>            asks for one and sends it as a Bearer header)
//   GET /events                   Server-Sent Events of every run the caller may see
//                                 (state and progress, each with the run's id): the run
//                                 list's live updates in one stream, not one per run
//   GET /runs/{id}/snapshots      the snapshots of a succeeded run: index, time, step
//                                 ("final" last, when the file has /final)
//   GET /runs/{id}/snapshots/{n}  one snapshot for the 3-D view: positions,
//                                 orientations (w, x, y, z body -> world), cluster,
//                                 broken (the body's cluster has a broken bond) and
//                                 fragment (component of the intact-bond graph)
//   GET /runs/{id}/shapes         the shapes (core vertices, faces, rounding radius) and
//                                 each body's shape and cluster
//
// The web root is --web-root, by default ../share/tube-dem/web beside the dem-server
// executable (where the build puts it, server/web/web.cmake). Without it / and
// /static/ answer 503 saying so, and the API works as before.
#pragma once

#include <string>

namespace tube::server {

class HttpApi;

// Adds the routes above to `api` (called from HttpApi's constructor).
void add_web_routes(HttpApi& api);

// The media type dem-server sends for a file name ("app.js" -> "text/javascript;
// charset=utf-8"); application/octet-stream when the extension is unknown.
std::string web_content_type(const std::string& name);

// A path below the web root is safe when it is relative and has no empty, "." or
// ".." segment, backslash or NUL (after the URL decoding httplib did).
bool web_path_is_safe(const std::string& rel);

}  // namespace tube::server
