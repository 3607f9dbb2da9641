// The ltnav executable: parse the command line and run the subcommand.

#include <string>
#include <vector>

#include "server/cli/cli.h"

int main(int argc, char** argv) {
  return ltnav::server::Main(std::vector<std::string>(argv + 1, argv + argc));
}
