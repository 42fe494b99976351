#pragma once
// Expected<T>: a value or a cup::Error. Hand-written because clang 14 has no std::expected;
// the interface is the subset of std::expected cupd uses, so that it can become an alias later.
// Neither thread-safe nor thread-bound: a plain value type.

#include <cassert>
#include <type_traits>
#include <utility>
#include <variant>

#include <cup/core/error.h>

namespace cup {

// Marks the error alternative when constructing an Expected: `return Unexpected{err};`.
struct Unexpected {
    Error error;
};

inline Unexpected fail(Error error) { return Unexpected{std::move(error)}; }

template <typename T>
class [[nodiscard]] Expected {
public:
    Expected(T value) : state_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit by design
    Expected(Unexpected unexpected)  // NOLINT: implicit by design
        : state_(std::in_place_index<1>, std::move(unexpected.error)) {}
    Expected(Error error) : state_(std::in_place_index<1>, std::move(error)) {}  // NOLINT

    bool hasValue() const { return state_.index() == 0; }
    explicit operator bool() const { return hasValue(); }

    T& value() & {
        assert(hasValue());
        return std::get<0>(state_);
    }
    const T& value() const& {
        assert(hasValue());
        return std::get<0>(state_);
    }
    T&& value() && {
        assert(hasValue());
        return std::get<0>(std::move(state_));
    }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }

    const Error& error() const& {
        assert(!hasValue());
        return std::get<1>(state_);
    }
    Error&& error() && {
        assert(!hasValue());
        return std::get<1>(std::move(state_));
    }

private:
    std::variant<T, Error> state_;
};

template <>
class [[nodiscard]] Expected<void> {
public:
    Expected() = default;
    Expected(Unexpected unexpected) : error_(std::move(unexpected.error)), ok_(false) {}  // NOLINT
    Expected(Error error) : error_(std::move(error)), ok_(false) {}                    // NOLINT

    bool hasValue() const { return ok_; }
    explicit operator bool() const { return ok_; }
    const Error& error() const& {
        assert(!ok_);
        return error_;
    }
    Error&& error() && {
        assert(!ok_);
        return std::move(error_);
    }

private:
    Error error_;
    bool ok_ = true;
};

// Success or an Error, for calls that return nothing.
using Status = Expected<void>;

inline Status ok() { return {}; }

}  // namespace cup

// Propagates the error of an Expected expression out of the enclosing function.
#define CUP_TRY(expr)                                                   \
    do {                                                                \
        if (auto cup_try_result_ = (expr); !cup_try_result_) {          \
            return ::cup::fail(std::move(cup_try_result_).error());     \
        }                                                               \
    } while (false)

// Assigns the value of an Expected expression to `target`, or returns its error.
#define CUP_ASSIGN(target, expr)                                        \
    do {                                                                \
        auto cup_assign_result_ = (expr);                               \
        if (!cup_assign_result_) {                                      \
            return ::cup::fail(std::move(cup_assign_result_).error());  \
        }                                                               \
        target = std::move(*cup_assign_result_);                        \
    } while (false)

