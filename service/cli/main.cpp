// SPDX-License-Identifier: MIT
#include "bluenoise/service/commands.h"

int main(int argc, char** argv) { return bluenoise::run_command_line(argc, argv); }
