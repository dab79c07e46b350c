// The exit-code rule of every command (app/main.cc, README.md): 0 success,
// 1 bad input or a failure (a file missing or malformed), 2 a usage error (the command
// line is wrong whatever the files hold: CLI11's own errors and our flag checks).

#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace s2m::testing {
namespace {

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

const std::filesystem::path& sample_db() { return sample_database_file(); }

std::string sketch() { return q(source_dir() / "data" / "sketches" / "walk.json"); }

struct Case {
  std::string args;
  int exit_code;
  std::string message;  // part of the output
};

void expect_all(const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    const CommandResult r = run_app(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << "sketch2mocap " << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos)
        << "sketch2mocap " << c.args << ": expected \"" << c.message << "\" in\n"
        << r.output;
  }
}

TEST(ExitCodeTest, HelpAndVersionAreSuccess) {
  std::vector<Case> cases = {{"--help", 0, "Subcommands:"}, {"--version", 0, "sketch2mocap 0.1.0"}};
  for (const char* cmd : {"index", "info", "query", "eval", "serve", "blend", "render"})
    cases.push_back({std::string(cmd) + " --help", 0, "Options:"});
  expect_all(cases);
}

TEST(ExitCodeTest, UsageErrorsAreTwoForEveryCommand) {
  const std::string db = q(sample_db());
  expect_all({
      {"", 2, "A subcommand is required"},
      {"moonwalk", 2, "A subcommand is required"},
      // A missing argument, an unknown flag, a value of the wrong type or out of range.
      {"index -o x.s2m", 2, "paths is required"},
      {"index " + q(source_dir() / "data" / "sample") + " -o x.s2m --resample sometimes", 2, "--resample"},
      {"info", 2, "database is required"},
      {"info " + db + " --colour", 2, "--colour"},
      {"query " + db, 2, "sketch is required"},
      {"query " + db + " " + sketch() + " --top 0", 2, "--top"},
      {"query " + db + " " + sketch() + " --top many", 2, "--top"},
      {"eval " + db + " --jitter 2", 2, "--jitter"},
      {"serve " + db + " --port 70000", 2, "--port"},
      {"blend " + db, 2, "--output is required"},
      {"render " + db, 2, "--output is required"},
      // The commands' own checks of their flags.
      {"blend " + db + " -o out.bvh", 2, "give --clip"},
      {"blend " + db + " -o out.bvh --clip walk:zero-1", 2, "--clip walk:zero-1"},
      {"blend " + db + " -o out.bvh --timeline a.json --from-query b.json", 2, "not both"},
      {"render " + db + " -o out.txt --clip walk", 2, "render writes .mp4"},
      {"render " + db + " -o out.gif --sheet --clip walk", 2, "--sheet writes a .png"},
      {"render " + db + " -o out.png --size 3x3 --clip walk", 2, "--size 3x3"},
      {"render " + db + " -o out.png", 2, "which part of the database?"},
  });
}

TEST(ExitCodeTest, MissingOrBadInputIsOneForEveryCommand) {
  TempDir dir;
  const std::string db = q(sample_db());
  const std::string missing = q(dir / "missing.s2m");
  write_text(dir / "bad.json", "{\"poses\": [");
  expect_all({
      {"index " + q(dir / "nothing") + " -o " + q(dir / "o.s2m"), 1, "no such file or folder"},
      {"index " + q(source_dir() / "data" / "sample") + " -o " + q(dir / "o.s2m") + " --map " + q(dir / "map.json"), 1,
       "map.json: cannot open"},
      {"info " + missing, 1, "missing.s2m: cannot open the database"},
      {"query " + missing + " " + sketch(), 1, "missing.s2m: cannot open the database"},
      {"query " + db + " " + q(dir / "missing.json"), 1, "missing.json: cannot open the query file"},
      {"query " + db + " " + q(dir / "bad.json"), 1, "bad.json: not valid JSON"},
      {"eval " + missing, 1, "missing.s2m: cannot open the database"},
      {"serve " + missing + " --port 0", 1, "missing.s2m: cannot open the database"},
      {"blend " + missing + " -o " + q(dir / "o.bvh") + " --clip walk", 1, "missing.s2m: cannot open the database"},
      {"blend " + db + " -o " + q(dir / "o.bvh") + " --clip moonwalk", 1, "unknown clip \"moonwalk\""},
      {"blend " + db + " -o " + q(dir / "o.bvh") + " --timeline " + q(dir / "t.json"), 1,
       "t.json: cannot open the timeline file"},
      {"render " + missing + " -o " + q(dir / "o.png") + " --clip walk", 1, "missing.s2m: cannot open the database"},
      {"render " + q(dir / "missing.bvh") + " -o " + q(dir / "o.png"), 1, "missing.bvh: cannot open"},
  });
}

}  // namespace
}  // namespace s2m::testing
