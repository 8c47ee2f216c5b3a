#include "command.h"

int main(int argc, char** argv) { return odgs::runtime::run_main(argc, argv); }
