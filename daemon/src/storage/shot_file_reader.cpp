#include "shot_file_reader.h"

#include <exception>
#include <limits>
#include <string>
#include <vector>

#include <H5Cpp.h>

#include <cup/core/cube.h>

#include "hdf5_guard.h"

namespace cup::daemon::storage {
namespace {

// What the caller sees for a file that is HDF5 but not what we expect.
struct BadShot {
    std::string what;
};

H5::H5File openReadOnly(const std::filesystem::path& file) {
    H5::FileAccPropList fapl;
    // Shot files never change once renamed into place, so HDF5's flock buys nothing, and it
    // fails outright on file systems without locks (some NFS setups).
    H5Pset_file_locking(fapl.getId(), false, true);
    return H5::H5File(file.string(), H5F_ACC_RDONLY, H5::FileCreatPropList::DEFAULT, fapl);
}

bool exists(const H5::H5File& file, const char* path) {
    return H5Lexists(file.getId(), path, H5P_DEFAULT) > 0;
}

std::string readText(const H5::H5File& file, const char* name) {
    if (!file.attrExists(name)) return {};
    H5::Attribute attr = file.openAttribute(name);
    if (attr.getTypeClass() != H5T_STRING)
        throw BadShot{std::string("attribute ") + name + " is not text"};
    std::string text;
    attr.read(attr.getStrType(), text);
    return text;
}

nlohmann::json readJsonText(const H5::H5File& file, const char* name) {
    const std::string text = readText(file, name);
    if (text.empty()) return nlohmann::json::object();
    auto value = nlohmann::json::parse(text, nullptr, false);
    // Kept as the text it was when it is not JSON: the file is still a shot.
    return value.is_discarded() ? nlohmann::json(text) : value;
}

nlohmann::json readSummary(const H5::H5File& file) {
    if (!file.attrExists("summary"))
        throw BadShot{"no \"summary\" attribute: not a cupd shot file"};
    auto summary = nlohmann::json::parse(readText(file, "summary"), nullptr, false);
    if (!summary.is_object()) throw BadShot{"the \"summary\" attribute is not a JSON object"};
    return summary;
}

// Dims of a dataset that must have `rank` dimensions, checked against the allocation limit.
std::vector<hsize_t> shapeOf(const H5::DataSet& set, const char* path, int rank,
                             std::size_t elementSize) {
    const H5::DataSpace space = set.getSpace();
    if (space.getSimpleExtentNdims() != rank) {
        throw BadShot{std::string("/") + path + " should have " + std::to_string(rank) +
                      " dimensions, has " + std::to_string(space.getSimpleExtentNdims())};
    }
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    space.getSimpleExtentDims(dims.data());
    std::size_t count = 1;
    bool overflow = false;
    for (hsize_t d : dims) {
        if (d != 0 && count > std::numeric_limits<std::size_t>::max() / d) {
            overflow = true;
        } else {
            count *= static_cast<std::size_t>(d);
        }
    }
    // A damaged header can claim any size; refuse before allocating it.
    if (overflow || count > core::allocationLimitBytes() / elementSize) {
        throw BadShot{std::string("/") + path + " is larger than the allocation limit"};
    }
    return dims;
}

template <typename T>
std::vector<T> readAll(const H5::DataSet& set, const H5::PredType& memType, std::size_t count) {
    std::vector<T> values(count);
    if (count != 0) set.read(values.data(), memType);
    return values;
}

Expected<core::Image> readImage(const H5::H5File& file, const char* path) {
    const H5::DataSet set = file.openDataSet(path);
    const auto dims = shapeOf(set, path, 2, sizeof(float));
    auto image =
        core::Image::create(static_cast<std::size_t>(dims[0]), static_cast<std::size_t>(dims[1]));
    if (!image) return image;
    if (image->size() != 0) set.read(image->data(), H5::PredType::NATIVE_FLOAT);
    return image;
}

Expected<ShotRecord> readRecord(const H5::H5File& file) {
    ShotRecord r;
    r.summary = readSummary(file);
    r.shotId = readText(file, "shot_id");
    r.softwareVersion = readText(file, "software_version");
    r.deviceSettings = readJsonText(file, "device_settings");
    r.reconstruction = readJsonText(file, "reconstruction");
    r.effectiveConfig = readJsonText(file, "config");
    if (exists(file, "raw")) {
        const H5::DataSet set = file.openDataSet("raw");
        const auto dims = shapeOf(set, "raw", 2, sizeof(std::uint16_t));
        r.raw.height = static_cast<std::size_t>(dims[0]);
        r.raw.width = static_cast<std::size_t>(dims[1]);
        r.raw.pixels =
            readAll<std::uint16_t>(set, H5::PredType::NATIVE_UINT16, r.raw.height * r.raw.width);
    }
    if (exists(file, "mask")) {
        const H5::DataSet set = file.openDataSet("mask");
        const auto dims = shapeOf(set, "mask", 2, 1);
        r.maskHeight = static_cast<std::size_t>(dims[0]);
        r.maskWidth = static_cast<std::size_t>(dims[1]);
        r.mask = readAll<std::uint8_t>(set, H5::PredType::NATIVE_UINT8, r.maskHeight * r.maskWidth);
    }
    if (exists(file, "mask_calibrated")) {
        auto image = readImage(file, "mask_calibrated");
        if (!image) return fail(std::move(image).error());
        r.calibratedMask = std::move(*image);
    }
    if (exists(file, "dark")) {
        auto image = readImage(file, "dark");
        if (!image) return fail(std::move(image).error());
        r.dark = std::move(*image);
    }
    if (exists(file, "cube")) {
        const H5::DataSet set = file.openDataSet("cube");
        const auto dims = shapeOf(set, "cube", 3, sizeof(float));
        auto cube = core::Cube::create({static_cast<std::size_t>(dims[0]),
                                        static_cast<std::size_t>(dims[1]),
                                        static_cast<std::size_t>(dims[2])});
        if (!cube) return fail(std::move(cube).error());
        if (cube->size() != 0) set.read(cube->data(), H5::PredType::NATIVE_FLOAT);
        r.cube = std::move(*cube);
    }
    auto readDoubles = [&](const char* path) {
        if (!exists(file, "analysis") || !exists(file, path)) return std::vector<double>();
        const H5::DataSet set = file.openDataSet(path);
        const auto dims = shapeOf(set, path, 1, sizeof(double));
        return readAll<double>(set, H5::PredType::NATIVE_DOUBLE, static_cast<std::size_t>(dims[0]));
    };
    r.timesPs = readDoubles("analysis/times_ps");
    r.anglesDeg = readDoubles("analysis/angles_deg");
    return r;
}

// Runs `body` on the open file under the HDF5 lock; every failure becomes one message.
template <typename T, typename Body>
Expected<T> withFile(const std::filesystem::path& path, Body body) {
    const std::string prefix = "cannot read " + path.string() + ": ";
    Hdf5Lock lock;
    try {
        const H5::H5File file = openReadOnly(path);
        return body(file);
    } catch (const BadShot& e) {
        return Error::internal(prefix + e.what);
    } catch (const H5::Exception& e) {
        std::string cause = lock.takeError();
        if (cause.empty()) cause = e.getDetailMsg();
        return Error::internal(prefix + cause);
    } catch (const std::exception& e) {
        return Error::internal(prefix + e.what());
    }
}

}  // namespace

Expected<nlohmann::json> readShotSummary(const std::filesystem::path& file) {
    return withFile<nlohmann::json>(
        file, [](const H5::H5File& f) -> Expected<nlohmann::json> { return readSummary(f); });
}

Expected<ShotRecord> readShotFile(const std::filesystem::path& file) {
    return withFile<ShotRecord>(file, [](const H5::H5File& f) { return readRecord(f); });
}

}  // namespace cup::daemon::storage
