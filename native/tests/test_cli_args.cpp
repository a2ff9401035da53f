// SPDX-License-Identifier: GPL-3.0-or-later
// The option parser of the coverbal tool (cli/args.h): every accepted form, every refusal, the help table.
#include <gtest/gtest.h>

#include "cli/args.h"

using namespace coverbal::cli;

namespace {

const std::vector<OptionSpec> kSpecs = {
    {"output", 'o', true, false, "file to write", "FILE"},
    {"fps", 0, true, false, "frame rate", "FPS"},
    {"take", 0, true, true, "a take", "T"},
    {"beat-timing", 0, false, false, "a flag", ""},
};

Args parse(std::vector<std::string> argv) { return Args(argv, kSpecs); }

}  // namespace

TEST(CliArgs, LongShortInlineAndFlags) {
  const Args a = parse({"in.wav", "--fps", "24", "-o", "out.bvh", "--take=a:b", "--take", "c:d", "--beat-timing"});
  EXPECT_EQ(a.positionals(), std::vector<std::string>{"in.wav"});
  EXPECT_EQ(a.get("output"), "out.bvh");
  EXPECT_DOUBLE_EQ(a.get_double("fps", 0), 24.0);
  EXPECT_EQ(a.all("take"), (std::vector<std::string>{"a:b", "c:d"}));
  EXPECT_TRUE(a.has("beat-timing"));
  EXPECT_FALSE(a.help());
  EXPECT_EQ(a.get("missing", "fallback"), "fallback");
  EXPECT_EQ(a.get_int("missing", 7), 7);
}

TEST(CliArgs, DashDashAndDashAreArguments) {
  const Args a = parse({"--", "--fps", "-", "-o"});
  EXPECT_EQ(a.positionals(), (std::vector<std::string>{"--fps", "-", "-o"}));
  EXPECT_FALSE(a.has("fps"));
  EXPECT_EQ(parse({"-"}).positionals(), std::vector<std::string>{"-"});
}

TEST(CliArgs, HelpAnywhere) {
  EXPECT_TRUE(parse({"x", "--help"}).help());
  EXPECT_TRUE(parse({"-h"}).help());
}

TEST(CliArgs, RefusalsAreUsageErrorsNamingTheOption) {
  auto refused = [](std::vector<std::string> argv, const std::string& says) {
    try {
      parse(argv);
      ADD_FAILURE() << "accepted: " << argv[0];
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  refused({"--fsp", "24"}, "unknown option --fsp");
  refused({"-x"}, "unknown option -x");
  refused({"-oo"}, "unknown option -oo");
  refused({"--fps"}, "--fps needs a value");
  refused({"--fps", "24", "--fps", "25"}, "--fps given twice");
  refused({"--beat-timing=yes"}, "--beat-timing takes no value");
}

TEST(CliArgs, NumbersMustBeWholeAndFinite) {
  for (const std::string v : {"24x", "", "nan", "inf", "1e999", "twenty"}) {
    EXPECT_THROW(parse({"--fps", v}).get_double("fps", 0), UsageError) << v;
  }
  EXPECT_DOUBLE_EQ(parse({"--fps=29.97"}).get_double("fps", 0), 29.97);
  EXPECT_DOUBLE_EQ(parse({"--fps", "-1"}).get_double("fps", 0), -1.0);  // the command checks the range
  for (const std::string v : {"1.5", "3x", "99999999999999999999999"}) {
    EXPECT_THROW(parse({"--fps", v}).get_int("fps", 0), UsageError) << v;
  }
  EXPECT_EQ(parse({"--fps", "-3"}).get_int("fps", 0), -3);
}

TEST(CliArgs, DescribeListsEveryOptionOnce) {
  const std::string d = Args::describe(kSpecs);
  for (const auto& s : kSpecs) {
    const std::string flag = "--" + s.name;
    const auto at = d.find(flag);
    ASSERT_NE(at, std::string::npos) << flag;
    EXPECT_EQ(d.find(flag + (s.takes_value ? " " : ""), at + 1), std::string::npos) << flag << " listed twice";
    EXPECT_NE(d.find(s.help), std::string::npos) << s.help;
  }
  EXPECT_NE(d.find("-o, --output FILE"), std::string::npos) << d;
  EXPECT_NE(d.find("a take (repeatable)"), std::string::npos) << d;
  EXPECT_NE(d.find("-h, --help"), std::string::npos) << d;
}
