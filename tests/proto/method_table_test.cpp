#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <cup/proto/method_table.h>

#include "test_paths.h"

namespace cup::proto {
namespace {
namespace CUP_TEST_FILE_SCOPE {

MethodSpec moveSpec() {
    return {"stage.move",
            Role::kOperator,
            "Move the delay stage",
            {{"delay_fs", schema::number(-1e6, 1e6), false, "target delay"},
             {"position_um", schema::number(), false, ""},
             {"wait", schema::boolean(), false, ""}},
            schema::object()};
}

TEST(MethodTable, ValidParamsPassByNameAndByPosition) {
    auto byName = validateParams(moveSpec(), Json::parse(R"({"delay_fs": 30, "wait": false})"));
    ASSERT_TRUE(byName);
    EXPECT_EQ(byName->value("delay_fs", 0.0), 30.0);
    EXPECT_FALSE(byName->value("wait", true));
    auto byPosition = validateParams(moveSpec(), Json::parse("[30, null]"));
    ASSERT_FALSE(byPosition);  // null is no number
    auto positional = validateParams(moveSpec(), Json::parse("[30, 4.5, true]"));
    ASSERT_TRUE(positional);
    EXPECT_EQ(positional->value("position_um", 0.0), 4.5);
    EXPECT_TRUE(validateParams(moveSpec(), nullptr));
}

TEST(MethodTable, BadParamsNameTheFieldExpectedAndGot) {
    auto wrongType = validateParams(moveSpec(), Json::parse(R"({"delay_fs": "thirty"})"));
    ASSERT_FALSE(wrongType);
    EXPECT_EQ(wrongType.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(wrongType.error().data.at("field")), "delay_fs");
    EXPECT_NE(std::get<std::string>(wrongType.error().data.at("expected")).find("number"),
              std::string::npos);
    EXPECT_NE(std::get<std::string>(wrongType.error().data.at("got")).find("thirty"),
              std::string::npos);

    auto outOfRange = validateParams(moveSpec(), Json::parse(R"({"delay_fs": 2e6})"));
    ASSERT_FALSE(outOfRange);
    EXPECT_NE(outOfRange.error().message.find("1000000"), std::string::npos);

    auto unknown = validateParams(moveSpec(), Json::parse(R"({"delay": 3})"));
    ASSERT_FALSE(unknown);
    EXPECT_NE(unknown.error().message.find("delay_fs"), std::string::npos);  // suggests names

    MethodSpec required{"shot.get", Role::kObserver, "", {{"shot_id", schema::string(), true, ""}}};
    auto missing = validateParams(required, Json::object());
    ASSERT_FALSE(missing);
    EXPECT_EQ(std::get<std::string>(missing.error().data.at("field")), "shot_id");

    MethodSpec choice{"x", Role::kObserver, "", {{"fault", schema::oneOf({"a", "b"}), true, ""}}};
    EXPECT_TRUE(validateParams(choice, Json::parse(R"({"fault":"b"})")));
    EXPECT_FALSE(validateParams(choice, Json::parse(R"({"fault":"c"})")));

    MethodSpec list{"y", Role::kObserver, "",
                    {{"delays_fs", schema::arrayOf(schema::number(), 3), true, ""}}};
    EXPECT_TRUE(validateParams(list, Json::parse(R"({"delays_fs":[1,2,3]})")));
    auto badElement = validateParams(list, Json::parse(R"({"delays_fs":[1,"2"]})"));
    ASSERT_FALSE(badElement);
    EXPECT_EQ(std::get<std::string>(badElement.error().data.at("field")), "delays_fs[1]");
    EXPECT_FALSE(validateParams(list, Json::parse(R"({"delays_fs":[1,2,3,4]})")));
}

TEST(MethodTable, StringsHaveAMaximumLengthInCharacters) {
    MethodSpec spec{"shot.acquire", Role::kOperator, "", {{"label", schema::string(), false, ""}}};
    EXPECT_EQ(spec.params[0].schema["maxLength"], schema::kMaxTextLength);
    const std::string atLimit(schema::kMaxTextLength, 'x');
    EXPECT_TRUE(validateParams(spec, Json{{"label", atLimit}}));
    auto over = validateParams(spec, Json{{"label", atLimit + "x"}});
    ASSERT_FALSE(over);
    EXPECT_EQ(over.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(over.error().data.at("field")), "label");
    EXPECT_NE(over.error().message.find(std::to_string(schema::kMaxTextLength)), std::string::npos);
    // Characters, not bytes: 256 two-byte characters pass.
    std::string accents;
    for (std::size_t k = 0; k < schema::kMaxTextLength; ++k) accents += "\xc3\xa9";
    auto accented = validateParams(spec, Json{{"label", accents}});
    EXPECT_TRUE(accented) << (accented ? "" : accented.error().describe());
    EXPECT_FALSE(validateParams(spec, Json{{"label", accents + "\xc3\xa9"}}));
}

// Found while writing tests/fuzz: `got` quoted the first 77 bytes of the value, which could end
// inside a multi-byte character; the response then could not be printed (dump() threw in the io
// thread).
TEST(MethodTable, LongValuesAreCutAtACharacterBoundary) {
    // é (2 bytes), ✓ (3 bytes), 😀 (4 bytes) at every offset around the cut.
    const std::string wide = "\xc3\xa9\xe2\x9c\x93\xf0\x9f\x98\x80";
    for (std::size_t prefix = 68; prefix < 80; ++prefix) {
        const Json value = std::string(prefix, 'a') + wide + wide;
        auto r = validateParams(moveSpec(), Json{{"delay_fs", value}});
        ASSERT_FALSE(r);
        const std::string got = std::get<std::string>(r.error().data.at("got"));
        EXPECT_NE(got.find("..."), std::string::npos) << prefix;
        EXPECT_NO_THROW((void)Json(got).dump()) << prefix;
        EXPECT_NO_THROW((void)Json(r.error().message).dump()) << prefix;
    }
}

TEST(MethodTable, DispatchAndDescriptionComeFromOneTable) {
    struct Ctx {
        int calls = 0;
    };
    MethodTable<Ctx> table;
    table.add(moveSpec(), [](Ctx& c, const Params& p) -> Expected<Json> {
        ++c.calls;
        return Json{{"delay_fs", p.value("delay_fs", 0.0)}};
    });
    Ctx ctx;
    const auto* entry = table.find("stage.move");
    ASSERT_NE(entry, nullptr);
    auto result = entry->handler(ctx, *validateParams(entry->spec, Json{{"delay_fs", 5}}));
    ASSERT_TRUE(result);
    EXPECT_EQ((*result)["delay_fs"], 5.0);
    EXPECT_EQ(ctx.calls, 1);
    EXPECT_EQ(table.find("nope"), nullptr);

    const Json summaries = methodSummaries(table.specs());
    ASSERT_EQ(summaries.size(), 1u);
    EXPECT_EQ(summaries[0]["role"], "operator");
    EXPECT_EQ(summaries[0]["params"], Json::parse(R"(["delay_fs","position_um","wait"])"));
}

TEST(MethodTable, OpenRpcDocumentIsValidAgainstTheMetaSchema) {
    if (!cup::test::haveShared("data/openrpc/schema.json")) {
        GTEST_SKIP() << "../shared/data/openrpc/schema.json is absent: cannot validate";
    }
    MethodSpec other{"system.info", Role::kObserver, "Who the daemon is", {}, schema::object()};
    const MethodSpec move = moveSpec();
    const Json doc = openRpcDocument({&move, &other}, "cupd", "0.1.0");
    const auto path = std::filesystem::temp_directory_path() / "cup_openrpc_test.json";
    std::ofstream(path) << doc.dump();
    const std::string script =
        "import json,sys; from jsonschema import Draft7Validator as V; "
        "V(json.load(open(sys.argv[1]))).validate(json.load(open(sys.argv[2]))); print('valid')";
    auto r = cup::test::runCommand("/usr/bin/python3 -c \"" + script + "\" " +
                                       cup::test::sharedDir() + "/data/openrpc/schema.json " +
                                       path.string(),
                                   true);
    std::filesystem::remove(path);
    if (r.output.find("No module named 'jsonschema'") != std::string::npos) {
        GTEST_SKIP() << "python3-jsonschema is not installed";
    }
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("valid"), std::string::npos) << r.output;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::proto
