// The sources' own rules, checked on the tree: no function in src/ or include/ longer than
// 150 lines (scripts/long_functions.py; the lines of a data table do not count), and the
// check itself finds a long function and passes a short one and a table.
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

}  // namespace
