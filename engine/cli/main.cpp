// `dem`: the engine CLI (DESIGN.md section 5). Thin: all logic lives in tube_scene.
#include "scene/cli.hpp"

int main(int argc, char** argv) { return tube::dem_main(argc, argv); }
