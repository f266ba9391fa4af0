// The file primitives every writer shares: bounded reads, atomic writes and the one policy for
// folders (sync_folder).
#include <brdfkit/data_formats/file_io.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace brdfkit {
namespace {

TEST(FileIo, AtomicWriteReplacesTheFileAndLeavesNoTemporary) {
    test::TempDir dir;
    ASSERT_TRUE(write_file_atomic(dir / "a.txt", "first"));
    ASSERT_TRUE(write_file_atomic(dir / "a.txt", "second"));
    auto back = read_file_bytes(dir / "a.txt");
    ASSERT_TRUE(back) << back.error().to_string();
    EXPECT_EQ(*back, "second");
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file() ? 1 : 0;
    EXPECT_EQ(files, 1);
}

TEST(FileIo, AtomicWriteIntoAMissingFolderNamesTheFile) {
    test::TempDir dir;
    auto w = write_file_atomic(dir / "no_such_folder" / "x.bin", "bytes");
    ASSERT_FALSE(w);
    EXPECT_EQ(w.error().code, ErrorCode::Io);
    EXPECT_NE(w.error().message.find("x.bin"), std::string::npos) << w.error().message;
}

TEST(FileIo, SyncFolderSyncsAFolderAndNamesWhatItCannotOpen) {
    test::TempDir dir;
    EXPECT_TRUE(sync_folder(dir.path()));
    EXPECT_TRUE(sync_parent_folder(dir / "anything"));
    auto missing = sync_folder(dir / "gone");
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::Io);
    EXPECT_NE(missing.error().message.find("gone"), std::string::npos) << missing.error().message;
    ASSERT_TRUE(write_file_atomic(dir / "plain.txt", "x"));
    auto not_a_folder = sync_folder(dir / "plain.txt");
    ASSERT_FALSE(not_a_folder);
    EXPECT_NE(not_a_folder.error().message.find("plain.txt"), std::string::npos) << not_a_folder.error().message;
}

}  // namespace
}  // namespace brdfkit
