// What one line may ask for: batch limits, and a request whose handler throws.
#include <cup/daemon/dispatcher.h>
#include <gtest/gtest.h>

#include <vector>

namespace cup::daemon {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace s = proto::schema;

struct Harness {
    explicit Harness(DispatchLimits limits) : dispatcher(methods(), lock, limits) {
        session->role = proto::Role::kOperator;
        session->send = [this](std::string line) { lines.push_back(std::move(line)); };
    }
    static const DaemonMethods& methods() {
        static const DaemonMethods table = [] {
            DaemonMethods m;
            m.add({"echo.big", proto::Role::kObserver, "", {{"bytes", s::integer(0, 1e7), true, ""}}, s::object()},
                  [](CallContext&, const proto::Params& p) -> Expected<Json> {
                      return Json{{"text", std::string(p.at("bytes").get<std::size_t>(), 'x')}};
                  });
            m.add({"throws", proto::Role::kObserver, "", {}, s::object()},
                  [](CallContext&, const proto::Params&) -> Expected<Json> {
                      return Json(Json().value("missing", 0));  // nlohmann's type_error.306
                  });
            return m;
        }();
        return table;
    }
    Json answer(const std::string& line) {
        lines.clear();
        dispatcher.handleLine(line, session);
        EXPECT_EQ(lines.size(), 1u);
        return lines.empty() ? Json() : Json::parse(lines.back());
    }
    static std::string batchOf(int n, int bytes) {
        std::string line = "[";
        for (int k = 0; k < n; ++k) {
            if (k != 0) line.push_back(',');
            line += Json{{"jsonrpc", "2.0"}, {"id", k}, {"method", "echo.big"}, {"params", {{"bytes", bytes}}}}.dump();
        }
        return line + "]";
    }
    AdvisoryLock lock;
    Dispatcher dispatcher;
    std::shared_ptr<Session> session = std::make_shared<Session>();
    std::vector<std::string> lines;
};

TEST(Dispatcher, ABatchOverMaxBatchIsRefusedWholeAndNothingRuns) {
    Harness h({/*maxBatch=*/3, /*maxBatchReplyBytes=*/1 << 20});
    Json ok = h.answer(Harness::batchOf(3, 4));
    ASSERT_TRUE(ok.is_array());
    EXPECT_EQ(ok.size(), 3u);
    Json refused = h.answer(Harness::batchOf(4, 4));
    ASSERT_TRUE(refused.is_object()) << refused.dump();
    EXPECT_EQ(refused["error"]["code"], -32600);
    EXPECT_EQ(refused["error"]["data"]["limit"], 3);
    EXPECT_NE(refused["error"]["message"].get<std::string>().find("limits.max_batch"), std::string::npos);
}

TEST(Dispatcher, ABatchWhoseRepliesOutgrowTheCapGetsOneErrorInstead) {
    // 10 replies of 1000 bytes under a 5000-byte cap: the replies are never all held.
    Harness h({/*maxBatch=*/100, /*maxBatchReplyBytes=*/5000});
    Json small = h.answer(Harness::batchOf(3, 1000));
    ASSERT_TRUE(small.is_array());
    EXPECT_EQ(small.size(), 3u);
    EXPECT_EQ(small[2]["result"]["text"].get<std::string>().size(), 1000u);
    Json big = h.answer(Harness::batchOf(10, 1000));
    ASSERT_TRUE(big.is_object()) << big.dump().substr(0, 200);
    EXPECT_EQ(big["error"]["code"], -32008);
    EXPECT_LT(h.lines.back().size(), 1000u);
}

TEST(Dispatcher, AHandlerThatThrowsIsAnInternalErrorForThatCallOnly) {
    Harness h({});
    Json thrown = h.answer(R"({"jsonrpc":"2.0","id":7,"method":"throws"})");
    EXPECT_EQ(thrown["id"], 7);
    EXPECT_EQ(thrown["error"]["code"], -32603);
    Json next = h.answer(R"({"jsonrpc":"2.0","id":8,"method":"echo.big","params":{"bytes":2}})");
    EXPECT_EQ(next["result"]["text"], "xx");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon
