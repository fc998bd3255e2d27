// Running the built `nacre` from a GoogleTest test, for the command-line tests that compare the tool's
// output with the library's own values (and so link the library). Every other command-line test is a shell
// script on tests/cli/lib.sh; both check bad input the same way: exit status 2, nothing on stdout, one line
// on stderr that names the field.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace nacre::testing_cli {

struct ToolResult {
  int status = -1;  // the exit status, -1 if the tool did not exit normally
  std::string out, err;
};

inline std::string ReadWhole(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `tool` (the path of the built nacre) with `args` (shell words, quoted by the caller), stdin from
// `stdin_path` when given; stdout and stderr are kept apart through files in a folder of this process.
inline ToolResult RunTool(const std::string& tool, const std::string& args,
                          const std::string& stdin_path = "") {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("nacre_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  std::string cmd = "'" + tool + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
  if (!stdin_path.empty()) cmd += " <'" + stdin_path + "'";
  const int raw = std::system(cmd.c_str());
  ToolResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadWhole(out);
  r.err = ReadWhole(err);
  std::filesystem::remove_all(dir);
  return r;
}

inline int CountLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Bad input: exit status 2, nothing on stdout, one line on stderr containing `needle`.
inline void ExpectBadInput(const ToolResult& r, const std::string& needle, const std::string& what = "") {
  EXPECT_EQ(r.status, 2) << what << "\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << what << "\n" << r.out;
  EXPECT_EQ(CountLines(r.err), 1) << what << ": expected one line: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << what << ": expected '" << needle << "' in: " << r.err;
}

}  // namespace nacre::testing_cli
