// dem-server's entry point, kept out of main.cpp so that the tests link it too.
#pragma once

namespace tube::server {

// `dem-server [serve] ...`, `dem-server token add|list|remove ...`, `dem-server
// version`. Returns the process exit code (0 ok, 1 runtime failure, 2 usage).
int server_main(int argc, char** argv);

}  // namespace tube::server
