#include <gtest/gtest.h>

#include <cup/proto/framing.h>

namespace cup::proto {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(LineFramer, SplitsLinesAcrossArbitraryChunks) {
    LineFramer f;
    const std::string stream = "{\"a\":1}\n{\"b\":2}\r\n\n{\"c\":3}\n";
    std::vector<std::string> lines;
    for (char c : stream) {  // one byte at a time: the worst fragmentation TCP can do
        ASSERT_TRUE(f.feed(std::string_view(&c, 1)));
        while (auto line = f.nextLine()) lines.push_back(*line);
    }
    EXPECT_EQ(lines, (std::vector<std::string>{"{\"a\":1}", "{\"b\":2}", "", "{\"c\":3}"}));
    EXPECT_EQ(f.buffered(), 0u);
}

TEST(LineFramer, HoldsAnIncompleteLine) {
    LineFramer f;
    ASSERT_TRUE(f.feed("abc\nde"));
    EXPECT_EQ(f.nextLine(), "abc");
    EXPECT_FALSE(f.nextLine());
    ASSERT_TRUE(f.feed("f\n"));
    EXPECT_EQ(f.nextLine(), "def");
}

TEST(LineFramer, LineAtTheLimitPassesOneByteMoreOverflows) {
    LineFramer f(8);
    ASSERT_TRUE(f.feed("12345678\n"));
    EXPECT_EQ(f.nextLine(), "12345678");
    EXPECT_FALSE(f.feed("123456789"));  // no newline yet, already too long
    EXPECT_TRUE(f.overflowed());
    EXPECT_FALSE(f.nextLine());

    LineFramer g(8);
    ASSERT_TRUE(g.feed("ok\n"));
    g.feed("123456789\nnext\n");  // the long line after a good one
    EXPECT_EQ(g.nextLine(), "ok");
    EXPECT_FALSE(g.nextLine());
    EXPECT_TRUE(g.overflowed());
}

TEST(LineFramer, ManyLinesDoNotGrowTheBuffer) {
    LineFramer f(1024);
    const std::string line(100, 'x');
    for (int k = 0; k < 10000; ++k) {
        ASSERT_TRUE(f.feed(line + "\n"));
        ASSERT_EQ(f.nextLine(), line);
    }
    EXPECT_EQ(f.buffered(), 0u);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::proto
