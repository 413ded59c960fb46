#include "facsmap/core/atomic_file.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/partial_outputs.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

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

TEST(PartialOutputs, AnInterruptRemovesWhatIsBeingWrittenAndNothingPublished) {
    // What the CLI does on SIGTERM, in a child process (removePartialOutputs keeps the registry locked: the process
    // must end next). A temporary being written goes; a published file and an unregistered one stay.
    test::ScratchDir dir("partial");
    const std::filesystem::path staged = dir / ".out.partial-1-0";
    std::filesystem::create_directories(staged / "shapes");
    std::ofstream(staged / "shapes" / "a.obj") << "v 0 0 0\n";
    std::ofstream(dir / "kept.txt") << "kept";
    EXPECT_EXIT(
        {
            PartialOutput partial(staged);
            PartialOutput published(dir / "published.txt");
            published.publish([&] { std::ofstream(dir / "published.txt") << "whole"; });
            { PartialOutput gone(dir / "kept.txt"); } // unregistered again when it goes out of scope
            const std::size_t removed = removePartialOutputs();
            ::_exit(removed == 1 ? 0 : 3);
        },
        ::testing::ExitedWithCode(0), "");
    EXPECT_FALSE(std::filesystem::exists(staged));
    EXPECT_EQ(contents(dir / "published.txt"), "whole");
    EXPECT_EQ(contents(dir / "kept.txt"), "kept");
}

TEST(PartialOutputs, AnAtomicWriteIsRegisteredUntilItsRename) {
    // The temporary of writeFileAtomically is a partial output while it is written: interrupted then, it goes.
    test::ScratchDir dir("partial");
    EXPECT_EXIT(
        {
            writeFileAtomically(dir / "a.txt", [](std::ostream& out) {
                out << "half";
                out.flush();
                ::_exit(removePartialOutputs() == 1 ? 0 : 3);
            });
        },
        ::testing::ExitedWithCode(0), "");
    EXPECT_EQ(entries(dir.path()), 0u);
}

} // namespace
} // namespace facsmap
