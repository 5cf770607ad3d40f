// `demctl`: the client of dem-server (DESIGN.md sections 5, 6). Thin: all logic lives in tube_client.
#include "commands.hpp"

int main(int argc, char** argv) { return tube::client::demctl_main(argc, argv); }
