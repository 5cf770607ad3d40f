// dem-server: the REST job service of DESIGN.md section 6 (all logic in tube_server).
#include "app.hpp"

int main(int argc, char** argv) { return tube::server::server_main(argc, argv); }
