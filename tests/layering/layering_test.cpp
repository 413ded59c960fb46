// The module table of docs/ARCHITECTURE.md held against every #include of the repository; and the checker itself held
// against small trees that break each rule once, so a checker that finds nothing cannot pass for a tree that keeps
// the rules.

#include "layering_check.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;
using namespace facsmap::layering;

namespace {

const fs::path kSource = FACSMAP_LAYERING_SOURCE_DIR;
const std::vector<std::string> kParents = {"solver", "engine"};

std::string joined(const std::vector<std::string>& lines) {
    std::string out;
    for (const std::string& l : lines) out += l + "\n";
    return out;
}

// A scratch tree with a table of three modules: low <- mid <- top, and side (uses low only).
class ScratchTree : public ::testing::Test {
  protected:
    void SetUp() override {
        root = fs::temp_directory_path() / ("facsmap-layering-" + std::to_string(std::random_device{}()));
        fs::create_directories(root / "docs");
        std::ofstream(root / "docs/ARCHITECTURE.md") << "<!-- layering:begin -->\n"
                                                        "| module | folder | holds | may use |\n"
                                                        "|---|---|---|---|\n"
                                                        "| low | solver/low | x | |\n"
                                                        "| mid | solver/mid | x | low |\n"
                                                        "| top | solver/top | x | low, mid |\n"
                                                        "| side | solver/side | x | low |\n"
                                                        "<!-- layering:end -->\n";
        write("solver/low/include/facsmap/low/a.hpp", "#pragma once\n");
        write("solver/low/src/a.cpp", "#include \"facsmap/low/a.hpp\"\n");
        write("solver/mid/include/facsmap/mid/b.hpp", "#pragma once\n#include \"facsmap/low/a.hpp\"\n");
        write("solver/mid/src/b.cpp", "#include \"facsmap/mid/b.hpp\"\n#include \"private.hpp\"\n");
        write("solver/mid/src/private.hpp", "#pragma once\n#include \"facsmap/mid/b.hpp\"\n");
        write("solver/top/include/facsmap/top/c.hpp", "#pragma once\n#include \"facsmap/mid/b.hpp\"\n");
        write("solver/top/src/c.cpp", "#include \"facsmap/top/c.hpp\"\n");
        write("solver/side/include/facsmap/side/d.hpp", "#pragma once\n");
        write("solver/side/src/d.cpp", "#include \"facsmap/side/d.hpp\"\n#include <vector>\n");
    }
    void TearDown() override { fs::remove_all(root); }
    void write(const std::string& relative, const std::string& text) {
        fs::create_directories((root / relative).parent_path());
        std::ofstream(root / relative) << text;
    }
    std::vector<std::string> check() {
        return checkTree(root, readModuleTable(root / "docs/ARCHITECTURE.md"), kParents);
    }
    fs::path root;
};

} // namespace

TEST(Layering, TheRepositoryKeepsTheModuleTable) {
    const auto modules = readModuleTable(kSource / "docs/ARCHITECTURE.md");
    ASSERT_GE(modules.size(), 12U);
    const std::vector<std::string> problems = checkTree(kSource, modules, kParents);
    EXPECT_TRUE(problems.empty()) << joined(problems);
}

TEST(Layering, TheTableSaysWhatTheIssueAsks) {
    const auto m = readModuleTable(kSource / "docs/ARCHITECTURE.md");
    EXPECT_TRUE(m.at("core").mayUse.empty());
    EXPECT_FALSE(m.at("registration").mayUse.count("transfer"));
    EXPECT_FALSE(m.at("transfer").mayUse.count("registration"));
    for (const char* engine : {"gpu", "playback", "render", "baselines"}) {
        for (const std::string& use : m.at(engine).mayUse) {
            EXPECT_TRUE(use == "core" || use == "rig" || use == "animation" || use == "shaders" ||
                        m.at(use).folder.rfind("engine/", 0) == 0)
                << engine << " may use " << use;
        }
    }
}

TEST_F(ScratchTree, AKeptTreeHasNoProblems) { EXPECT_TRUE(check().empty()) << joined(check()); }

TEST_F(ScratchTree, AForbiddenIncludeIsNamed) {
    write("solver/side/src/d.cpp", "#include \"facsmap/side/d.hpp\"\n#include \"facsmap/mid/b.hpp\"\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 1U) << joined(problems);
    EXPECT_NE(problems[0].find("solver/side/src/d.cpp:2"), std::string::npos) << problems[0];
    EXPECT_NE(problems[0].find("side may not use mid"), std::string::npos) << problems[0];
}

TEST_F(ScratchTree, AnUpwardIncludeIsNamed) {
    write("solver/low/src/a.cpp", "#include \"facsmap/low/a.hpp\"\n#include <facsmap/top/c.hpp>\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 1U) << joined(problems);
    EXPECT_NE(problems[0].find("low may not use top"), std::string::npos) << problems[0];
}

TEST_F(ScratchTree, AnUnlistedModuleFolderIsNamed) {
    write("solver/extra/src/e.cpp", "\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 1U) << joined(problems);
    EXPECT_NE(problems[0].find("solver/extra"), std::string::npos) << problems[0];
}

TEST_F(ScratchTree, AReachIntoAnotherModulesSourcesIsNamed) {
    write("solver/top/src/c.cpp", "#include \"facsmap/top/c.hpp\"\n#include \"../../mid/src/private.hpp\"\n");
    write("solver/side/src/d.cpp", "#include \"private.hpp\"\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 2U) << joined(problems);
}

TEST_F(ScratchTree, ACycleBetweenConceptsIsNamed) {
    write("solver/low/include/facsmap/low/f.hpp", "#pragma once\n#include \"facsmap/low/a.hpp\"\n");
    write("solver/low/src/f.cpp", "#include \"facsmap/low/f.hpp\"\n");
    write("solver/low/src/a.cpp", "#include \"facsmap/low/a.hpp\"\n#include \"facsmap/low/f.hpp\"\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 1U) << joined(problems);
    EXPECT_NE(problems[0].find("cycle"), std::string::npos) << problems[0];
}

TEST_F(ScratchTree, APrivateHeaderOfAConceptIsNoCycle) {
    // b.cpp includes private.hpp, which includes b.hpp: one concept's implementation header, not a cycle.
    EXPECT_TRUE(check().empty()) << joined(check());
}

TEST_F(ScratchTree, AShaderIsHeldToTheTableToo) {
    std::ofstream(root / "docs/ARCHITECTURE.md") << "<!-- layering:begin -->\n"
                                                    "| low | solver/low | x | |\n"
                                                    "| mid | solver/mid | x | low |\n"
                                                    "| shaders | shaders | x | low |\n"
                                                    "<!-- layering:end -->\n";
    write("solver/low/include/facsmap/low/a.h", "#define A 1\n");
    write("shaders/common.glsl", "#include \"facsmap/low/a.h\"\n");
    write("shaders/ok.comp", "#include \"common.glsl\"\n");
    for (const char* gone : {"solver/top", "solver/side"}) fs::remove_all(root / gone);
    EXPECT_TRUE(check().empty()) << joined(check());
    write("shaders/bad.frag", "#include \"facsmap/mid/b.hpp\"\n");
    const auto problems = check();
    ASSERT_EQ(problems.size(), 1U) << joined(problems);
    EXPECT_NE(problems[0].find("shaders may not use mid"), std::string::npos) << problems[0];
}

TEST_F(ScratchTree, ACyclicTableIsRefused) {
    std::ofstream(root / "docs/ARCHITECTURE.md") << "<!-- layering:begin -->\n"
                                                    "| low | solver/low | x | mid |\n"
                                                    "| mid | solver/mid | x | low |\n"
                                                    "<!-- layering:end -->\n";
    EXPECT_THROW(readModuleTable(root / "docs/ARCHITECTURE.md"), std::runtime_error);
}
