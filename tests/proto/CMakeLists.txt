cup_add_test_executable(proto_tests unit
    SOURCES
        framing_test.cpp
        jsonrpc_test.cpp
        method_table_test.cpp
        json_read_test.cpp
    LIBS cup::proto)
