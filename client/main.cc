#include "kaboum/client/cli.h"

int main(int argc, char** argv) { return kaboum::client::RunCli(argc, argv); }
