// docs/case-format.md is generated from the programs' key tables: it must match them.
#include <gtest/gtest.h>

#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

// Scenario: regenerating the case-format document from the built programs gives the committed
// file byte for byte (a key added to the code without regenerating the document fails here).
TEST(CaseFormat, DocumentMatchesTheKeyTables) {
  TempDir tmp;
  std::string generated = read_file(source("scripts/gen-case-format"));
  // Run the generator against a copy of the repository's docs path: write to a temp file.
  const std::string script = tmp.str("gen.sh");
  std::string text = generated;
  const std::string from = "out=$root/docs/case-format.md";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "out=" + tmp.str("case-format.md"));
  const std::string root_line = "root=$(cd \"$(dirname \"$0\")/..\" && pwd)";
  ASSERT_NE(text.find(root_line), std::string::npos);
  text.replace(text.find(root_line), root_line.size(), std::string("root=") + BEDSIM_SOURCE_DIR);
  write_file(script, text);
  const ProcessResult r = run_process({"bash", script, BEDSIM_BIN_DIR}, 60);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_file(tmp.str("case-format.md")), read_file(source("docs/case-format.md")))
      << "docs/case-format.md is out of date: run scripts/gen-case-format";
}

}  // namespace
}  // namespace bedsim::test
