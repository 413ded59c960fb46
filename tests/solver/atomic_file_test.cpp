#include "facsmap/core/atomic_file.hpp"

#include "facsmap/core/error.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

namespace facsmap {
namespace {

std::string contents(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

std::size_t entries(const std::filesystem::path& dir) {
    return static_cast<std::size_t>(std::distance(std::filesystem::directory_iterator(dir), {}));
}

TEST(AtomicFile, WritesAndReplaces) {
    test::ScratchDir dir("atomic");
    writeFileAtomically(dir / "a.txt", [](std::ostream& out) { out << "first"; });
    EXPECT_EQ(contents(dir / "a.txt"), "first");
    writeFileAtomically(
        dir / "a.txt", [](std::ostream& out) { out << "second"; }, false);
    EXPECT_EQ(contents(dir / "a.txt"), "second");
    EXPECT_EQ(entries(dir.path()), 1u);
}

TEST(AtomicFile, FailureKeepsTheOldFileAndRemovesTheTemporary) {
    test::ScratchDir dir("atomic");
    writeFileAtomically(dir / "a.txt", [](std::ostream& out) { out << "old"; });
    EXPECT_THROW(writeFileAtomically(dir / "a.txt",
                                     [](std::ostream& out) {
                                         out << "partial";
                                         throw std::runtime_error("generator failed");
                                     }),
                 IoError);
    EXPECT_THROW(writeFileAtomically(dir / "a.txt",
                                     [](std::ostream& out) {
                                         out << "partial";
                                         throw InvalidInput("bad mesh");
                                     }),
                 InvalidInput);
    EXPECT_THROW(writeFileAtomically(dir / "a.txt", [](std::ostream& out) { out.setstate(std::ios::badbit); }),
                 IoError);
    EXPECT_EQ(contents(dir / "a.txt"), "old");
    EXPECT_EQ(entries(dir.path()), 1u);
    EXPECT_THROW(writeFileAtomically(dir / "missing" / "a.txt", [](std::ostream& out) { out << "x"; }), IoError);
    // A directory in the way: the rename fails, the temporary is removed.
    std::filesystem::create_directories(dir / "taken" / "inner");
    EXPECT_THROW(writeFileAtomically(dir / "taken", [](std::ostream& out) { out << "x"; }), IoError);
    EXPECT_EQ(entries(dir.path()), 2u);
}

} // namespace
} // namespace facsmap
