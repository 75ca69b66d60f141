// isoparam: the command-line program. Each subcommand lives in its own file (cmd_*.cpp)
// and registers itself on the root parser; this file parses, dispatches and maps errors
// to exit statuses (0 success, 2 bad usage or bad input, 1 other failures, 3 a picture
// asked of a build without pictures).
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <vector>

#include "common.hpp"
#include "isoparam/config.hpp"
#include "mpi_session.hpp"
#include "signals.hpp"

#ifndef ISOPARAM_VERSION
#define ISOPARAM_VERSION "unknown"
#endif

int main(int argc, char** argv) {
  using namespace isoparam::cli;
  const MpiSession mpi(argc, argv);
  // Every rank of a distributed run meets the same errors (the library throws them on all
  // ranks alike): rank 0 says them once.
  if (mpi_rank() > 0) std::cerr.setstate(std::ios::badbit);
  CLI::App app{
      "isoparam: isosurfaces of 3-D scalar volumes, extracted by a face-consistent marching "
      "cubes whose vertices lie on lattice edges, and their parameterization by Nielson, Lee & "
      "Zhang 2004, 'Lifting curve parameterization methods to isosurfaces'."};
  app.name("isoparam");
#if ISOPARAM_WITH_VIZ
  app.set_version_flag("--version", "isoparam " ISOPARAM_VERSION);
#else
  app.set_version_flag("--version", "isoparam " ISOPARAM_VERSION " (built without pictures)");
#endif
  app.require_subcommand(1);
  app.footer(
      "Exit status: 0 success, 2 bad usage or bad input, 1 other failures (I/O, ...),\n"
      "3 a picture option in a build without pictures (ISOPARAM_BUILD_VIZ=OFF),\n"
      "130 / 143 interrupted by SIGINT / SIGTERM (outputs are complete or left as they were).\n"
      "Errors are one line on stderr: 'isoparam: error: <what and where>'.\n"
      "Run 'isoparam COMMAND --help' for a command's options.\n\n" +
      input_forms_help());

  std::vector<Subcommand> commands;
  commands.push_back(add_info_command(app));
  commands.push_back(add_extract_command(app));
  commands.push_back(add_flatten_command(app));
  commands.push_back(add_resample_command(app));

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    std::string hint = " (see 'isoparam --help')";
    bool any = false;
    for (const Subcommand& c : commands)
      if (c.app->parsed()) {
        any = true;
        hint = " (see 'isoparam " + c.app->get_name() + " --help')";
      }
    if (!any) {
      std::string names;
      for (const Subcommand& c : commands) names += (names.empty() ? "" : ", ") + c.app->get_name();
      const std::vector<std::string> rest = app.remaining();
      if (!rest.empty() && rest.front().rfind('-', 0) != 0)
        what = "unknown command '" + rest.front() + "'; the commands are " + names;
      else if (rest.empty())
        what = "no command given; the commands are " + names;
    }
    std::cerr << "isoparam: error: " << one_line(what) << hint << '\n';
    return kExitUsage;
  }

  install_signal_handlers();
  try {
    for (const Subcommand& c : commands)
      if (c.app->parsed()) {
        if (mpi_ranks() > 1 && c.app->get_name() != "flatten")
          throw UsageError(c.app->get_name() + " under mpirun with " +
                           std::to_string(mpi_ranks()) +
                           " ranks: only flatten runs distributed; run " + c.app->get_name() +
                           " without mpirun");
        const int status = c.run();
        if (const int sig = received_signal()) {  // came too late to stop anything
          std::cerr << "isoparam: interrupted by " << signal_name(sig)
                    << " after the run had finished; its outputs are complete\n";
          return signal_exit_status(sig);
        }
        return status;
      }
    std::cerr << "isoparam: error: no command given (see 'isoparam --help')\n";
    return kExitUsage;
  } catch (...) {
    return report_error(std::current_exception());
  }
}
