#include "server/log.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

TEST(Log, SyslogPrefixesAreTheJournalsPriorities) {
  EXPECT_EQ(SyslogPrefix(LogLevel::kError), "<3>");
  EXPECT_EQ(SyslogPrefix(LogLevel::kWarn), "<4>");
  EXPECT_EQ(SyslogPrefix(LogLevel::kInfo), "<6>");
  EXPECT_EQ(SyslogPrefix(LogLevel::kDebug), "<7>");
  EXPECT_EQ(SyslogPrefix(LogLevel::kTrace), "<7>");
}

std::string DeviceInode(int fd, long long inode_offset = 0) {
  struct stat st {};
  EXPECT_EQ(fstat(fd, &st), 0);
  return std::to_string(static_cast<unsigned long long>(st.st_dev)) + ":" +
         std::to_string(static_cast<long long>(st.st_ino) + inode_offset);
}

TEST(Log, TheJournalStreamMustNameTheDescriptorsFile) {
  test::TempDir dir;
  std::ofstream(dir.File("stream")) << "";
  const int fd = open(dir.File("stream").c_str(), O_WRONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);

  EXPECT_TRUE(JournalStreamMatches(DeviceInode(fd).c_str(), fd));
  EXPECT_FALSE(
      JournalStreamMatches(DeviceInode(fd, 1).c_str(), fd));  // another inode
  EXPECT_FALSE(JournalStreamMatches((DeviceInode(fd) + "x").c_str(), fd));
  EXPECT_FALSE(JournalStreamMatches("", fd));
  EXPECT_FALSE(JournalStreamMatches("journal", fd));
  EXPECT_FALSE(JournalStreamMatches(nullptr, fd));
  EXPECT_FALSE(
      JournalStreamMatches(DeviceInode(fd).c_str(), -1));  // no descriptor
  close(fd);
}

}  // namespace
}  // namespace ltnav::server
