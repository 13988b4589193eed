// The sources' own rules, checked on the tree: no function in src/ or include/ longer than
// 150 lines (scripts/long_functions.py; the lines of a data table do not count), and the
// check itself finds a long function and passes a short one and a table; every C++ source
// formatted by clang-format with the repository's .clang-format (scripts/format.sh --check).
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include "child_process.hpp"

namespace {

const std::string kSource = HFSD_SOURCE_DIR;
const std::string kScript = "/usr/bin/python3 " + kSource + "/scripts/long_functions.py";

TEST(LongFunctions, NoneInSrcOrInclude) {
  const hfsd_test::Outcome r = hfsd_test::runCommand(kScript + " " + kSource + "/src " + kSource + "/include", 120);
  EXPECT_EQ(r.code, 0) << "functions over 150 lines (split them into named stages):\n" << r.out << r.err;
  EXPECT_NE(r.out.find(", 0 functions over 150 lines"), std::string::npos) << r.out << r.err;
}

// A file with a function of 151 lines, one of 150, one of 10 lines holding a 200-line table,
// braces in strings and comments, a class with an inline member and a namespace.
TEST(LongFunctions, FindsTheLongOneOnly) {
  const std::string path = ::testing::TempDir() + "hfsd_long_" + std::to_string(::getpid()) + ".cpp";
  {
    std::ofstream f(path);
    f << "namespace a {\nclass C {\n public:\n  int get() const { return 1; }\n};\n";
    const auto body = [&](const char* name, int lines) {  // `lines` from signature to closing brace
      f << "int " << name << "(int x) {\n";
      for (int i = 0; i < lines - 4; ++i) f << "  x += " << i << ";  // { not a brace\n";
      f << "  const char* s = \"}\";\n  return x + (s != nullptr);\n}\n";
    };
    body("tooLong", 151);
    body("justRight", 150);
    f << "const int* table() {\n  static const int t[] = {\n";
    for (int i = 0; i < 200; ++i) f << "      " << i << ",\n";
    f << "  };\n  return t;\n}\n}  // namespace a\n";
  }
  const hfsd_test::Outcome r = hfsd_test::runCommand(kScript + " " + path, 60);
  std::remove(path.c_str());
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find(":6: tooLong: 151 lines"), std::string::npos) << r.out << r.err;
  EXPECT_EQ(r.out.find("justRight"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("table"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 functions over 150 lines"), std::string::npos) << r.out;
}

// clang-format 14 (scripts/install_deps.sh installs it) finds every source formatted; and
// finds a file that is not.
TEST(Format, EverySourceIsFormatted) {
  if (hfsd_test::runCommand("sh -c 'command -v clang-format-14'", 30).code != 0) {
    GTEST_SKIP() << "clang-format-14 is not installed (scripts/install_deps.sh installs it)";
  }
  const hfsd_test::Outcome r = hfsd_test::runCommand(kSource + "/scripts/format.sh --check", 300);
  EXPECT_EQ(r.code, 0) << "not formatted (run scripts/format.sh):\n" << r.out << r.err;
  EXPECT_NE(r.out.find("files checked"), std::string::npos) << r.out << r.err;
  // A badly formatted file next to the style file: the same check names it.
  const std::string dir = ::testing::TempDir() + "hfsd_format_" + std::to_string(::getpid());
  ASSERT_EQ(hfsd_test::runCommand("mkdir -p " + dir + " && cp " + kSource + "/.clang-format " + dir, 30).code, 0);
  {
    std::ofstream f(dir + "/bad.cpp");
    f << "int  f( int x ){return x;}\n";
  }
  const hfsd_test::Outcome bad =
      hfsd_test::runCommand("sh -c 'cd " + dir + " && clang-format-14 --style=file --dry-run -Werror bad.cpp'", 30);
  EXPECT_NE(bad.code, 0) << "clang-format accepted a file that is not formatted";
  hfsd_test::runCommand("rm -rf " + dir, 30);
}

}  // namespace
