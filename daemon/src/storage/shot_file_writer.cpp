#include "shot_file_writer.h"

#include <array>
#include <bit>
#include <exception>
#include <limits>
#include <set>

#include <H5Cpp.h>

#include "atomic_file.h"
#include "chunk_codec.h"
#include "hdf5_guard.h"

namespace cup::daemon::storage {
namespace {

// The chunks go to the file as they are in memory, bypassing HDF5's type conversion, and the
// file types are little-endian.
static_assert(std::endian::native == std::endian::little, "shot files assume a little-endian host");

// One dataset: its file type, shape, chunk shape, and the encoded chunks (frame-major order).
struct EncodedDataset {
    std::string path;
    const H5::PredType* fileType = nullptr;
    std::size_t elementSize = 0;
    std::vector<hsize_t> dims;
    std::vector<hsize_t> chunk;
    std::vector<Bytes> chunks;
};

Error shapeError(const std::filesystem::path& target, const std::string& what, std::size_t got,
                 std::size_t expected) {
    return Error::internal("cannot save " + target.string() + ": " + what + " has " +
                           std::to_string(got) + " values, its shape says " +
                           std::to_string(expected));
}

Expected<EncodedDataset> encode(std::string path, const H5::PredType& fileType,
                                std::size_t elementSize, const void* data,
                                std::vector<hsize_t> dims, std::vector<hsize_t> chunk) {
    EncodedDataset d{std::move(path), &fileType,        elementSize,
                     std::move(dims), std::move(chunk), {}};
    std::size_t chunkCount = 1;
    for (hsize_t c : d.chunk) chunkCount *= static_cast<std::size_t>(c);
    const std::size_t chunks = static_cast<std::size_t>(d.dims[0] / d.chunk[0]);
    auto encoded = encodeChunks(data, chunks, chunkCount, elementSize);
    if (!encoded) return fail(std::move(encoded).error());
    d.chunks = std::move(*encoded);
    return d;
}

Expected<std::vector<EncodedDataset>> encodeArrays(const ShotRecord& r,
                                                   const std::optional<ReconOf>& recon,
                                                   const std::filesystem::path& target) {
    std::vector<EncodedDataset> out;
    auto add = [&](Expected<EncodedDataset> d) -> Status {
        if (!d) return fail(std::move(d).error());
        out.push_back(std::move(*d));
        return ok();
    };
    const auto& raw = r.raw;
    if (!recon && !raw.pixels.empty()) {
        if (raw.pixels.size() != raw.height * raw.width) {
            return shapeError(target, "raw", raw.pixels.size(), raw.height * raw.width);
        }
        CUP_TRY(add(encode("raw", H5::PredType::STD_U16LE, 2, raw.pixels.data(),
                           {raw.height, raw.width}, {raw.height, raw.width})));
    }
    if (!r.mask.empty()) {
        if (r.mask.size() != r.maskHeight * r.maskWidth) {
            return shapeError(target, "mask", r.mask.size(), r.maskHeight * r.maskWidth);
        }
        CUP_TRY(add(encode("mask", H5::PredType::STD_U8LE, 1, r.mask.data(),
                           {r.maskHeight, r.maskWidth}, {r.maskHeight, r.maskWidth})));
    }
    auto addImage = [&](const char* name, const std::optional<core::Image>& image) -> Status {
        if (!image || image->size() == 0) return ok();
        return add(encode(name, H5::PredType::IEEE_F32LE, 4, image->data(),
                          {image->height(), image->width()}, {image->height(), image->width()}));
    };
    CUP_TRY(addImage("mask_calibrated", r.calibratedMask));
    CUP_TRY(addImage("dark", r.dark));
    if (r.cube && r.cube->size() != 0) {
        const auto& c = *r.cube;
        CUP_TRY(add(encode("cube", H5::PredType::IEEE_F32LE, 4, c.data(),
                           {c.frames(), c.height(), c.width()}, {1, c.height(), c.width()})));
    }
    return out;
}

void writeDataset(H5::H5File& file, const EncodedDataset& d) {
    const int rank = static_cast<int>(d.dims.size());
    H5::DSetCreatPropList dcpl;
    dcpl.setChunk(rank, d.chunk.data());
    if (d.elementSize > 1) dcpl.setShuffle();
    dcpl.setDeflate(static_cast<int>(kDeflateLevel));
    H5::DataSpace space(rank, d.dims.data());
    H5::DataSet set = file.createDataSet(d.path, *d.fileType, space, dcpl);
    std::vector<hsize_t> offset(d.dims.size(), 0);
    for (std::size_t c = 0; c < d.chunks.size(); ++c) {
        offset[0] = static_cast<hsize_t>(c) * d.chunk[0];
        // filter mask 0: every filter of the pipeline was applied to this chunk.
        if (H5Dwrite_chunk(set.getId(), H5P_DEFAULT, 0, offset.data(), d.chunks[c].size(),
                           d.chunks[c].data()) < 0) {
            throw H5::DataSetIException("H5Dwrite_chunk", "writing a chunk of /" + d.path);
        }
    }
}

void writeDoubles(H5::Group& group, const char* name, const std::vector<double>& values) {
    const std::array<hsize_t, 1> dims{values.size()};
    H5::DataSpace space(1, dims.data());
    H5::DataSet set = group.createDataSet(name, H5::PredType::IEEE_F64LE, space);
    if (!values.empty()) set.write(values.data(), H5::PredType::NATIVE_DOUBLE);
}

// Variable-length UTF-8: h5py reads it as str (a fixed-length string comes back as bytes).
void writeText(H5::H5Object& object, const std::string& name, const std::string& text) {
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    type.setCset(H5T_CSET_UTF8);
    H5::Attribute attr = object.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
    attr.write(type, text);
}

// nlohmann's dump throws on invalid UTF-8; a label should not cost the shot.
std::string jsonText(const nlohmann::json& value) {
    return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// h5py's own convention for numpy.bool_: an int8 enum FALSE/TRUE. Made per use, not kept in a
// static: an HDF5 object destroyed at exit would outlive the library and the lock.
H5::EnumType boolType() {
    H5::EnumType type(H5::PredType::NATIVE_INT8);
    std::int8_t no = 0;  // insert() takes void*, though it only reads
    std::int8_t yes = 1;
    type.insert("FALSE", &no);
    type.insert("TRUE", &yes);
    return type;
}

void writeScalar(H5::H5Object& object, const std::string& name, const nlohmann::json& value) {
    const H5::DataSpace scalar(H5S_SCALAR);
    if (value.is_string()) {
        writeText(object, name, value.get<std::string>());
    } else if (value.is_boolean()) {
        const std::int8_t b = value.get<bool>() ? 1 : 0;
        const H5::EnumType type = boolType();
        object.createAttribute(name, type, scalar).write(type, &b);
    } else if (value.is_number_unsigned() &&
               value.get<std::uint64_t>() >
                   static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        // JSON parsing makes every non-negative integer unsigned; only those int64 cannot hold
        // are written as uint64, so that a count is int64 whether it came from C++ or a client.
        const std::uint64_t u = value.get<std::uint64_t>();
        object.createAttribute(name, H5::PredType::STD_U64LE, scalar)
            .write(H5::PredType::NATIVE_UINT64, &u);
    } else if (value.is_number_integer()) {
        const std::int64_t i = value.get<std::int64_t>();
        object.createAttribute(name, H5::PredType::STD_I64LE, scalar)
            .write(H5::PredType::NATIVE_INT64, &i);
    } else if (value.is_number_float()) {
        const double d = value.get<double>();
        object.createAttribute(name, H5::PredType::IEEE_F64LE, scalar)
            .write(H5::PredType::NATIVE_DOUBLE, &d);
    }
}

// Every scalar of the summary as an attribute of its own, so that h5py users can read
// f.attrs["analysis.omega_deg_per_ps"] without parsing JSON. Arrays stay in "summary" only.
// `taken` grows as names are written: {"a.b": 1, "a": {"b": 2}} must not fail the save on a
// duplicate attribute; the first one wins.
void writeFlattened(H5::H5Object& object, const std::string& prefix, const nlohmann::json& value,
                    std::set<std::string>& taken) {
    for (const auto& [key, item] : value.items()) {
        if (key.empty() || key.find('/') != std::string::npos) continue;
        const std::string name = prefix.empty() ? key : prefix + "." + key;
        if (item.is_object()) {
            writeFlattened(object, name, item, taken);
        } else if (item.is_primitive() && !item.is_null() && taken.insert(name).second) {
            writeScalar(object, name, item);
        }
    }
}

std::string textOf(const nlohmann::json& summary, const char* key) {
    const auto it = summary.find(key);
    return it != summary.end() && it->is_string() ? it->get<std::string>() : std::string();
}

Bytes buildImage(const ShotRecord& r, const std::optional<ReconOf>& recon,
                 const std::vector<EncodedDataset>& datasets, const std::filesystem::path& target) {
    std::size_t estimate = std::size_t{1} << 20;
    for (const auto& d : datasets) {
        for (const auto& c : d.chunks) estimate += c.size();
    }
    // One allocation for the whole file: growing the core driver's buffer by small steps
    // costs a realloc and copy each (80 ms instead of 3 for a cube).
    H5::FileAccPropList fapl;
    fapl.setCore(estimate, false);
    // The name is only the library's label: with backing_store off nothing touches the disk.
    H5::H5File file(temporaryPath(target).string(), H5F_ACC_TRUNC, H5::FileCreatPropList::DEFAULT,
                    fapl);
    for (const auto& d : datasets) writeDataset(file, d);
    {
        H5::Group analysis = file.createGroup("analysis");
        writeDoubles(analysis, "times_ps", r.timesPs);
        writeDoubles(analysis, "angles_deg", r.anglesDeg);
    }
    std::set<std::string> taken = {
        "summary",         "shot_id",        "time",   "software_version",
        "device_settings", "reconstruction", "config", "recon_of",
        "recon_index",     "file",           "recons"};
    writeText(file, "summary", jsonText(r.summary));
    writeText(file, "shot_id", textOf(r.summary, "shot_id"));
    writeText(file, "time", textOf(r.summary, "time"));
    writeText(file, "software_version", r.softwareVersion);
    writeText(file, "device_settings", jsonText(r.deviceSettings));
    writeText(file, "reconstruction", jsonText(r.reconstruction));
    writeText(file, "config", jsonText(r.effectiveConfig));
    if (recon) {
        writeText(file, "recon_of", recon->shotId);
        writeScalar(file, "recon_index", nlohmann::json(recon->k));
    }
    writeFlattened(file, "", r.summary, taken);

    file.flush(H5F_SCOPE_GLOBAL);
    const ssize_t size = H5Fget_file_image(file.getId(), nullptr, 0);
    if (size < 0) throw H5::FileIException("H5Fget_file_image", "sizing the file image");
    Bytes image(static_cast<std::size_t>(size));
    if (H5Fget_file_image(file.getId(), image.data(), image.size()) != size) {
        throw H5::FileIException("H5Fget_file_image", "copying the file image");
    }
    file.close();
    return image;
}

}  // namespace

Expected<Bytes> shotFileImage(const ShotRecord& record, const std::optional<ReconOf>& recon,
                              const std::filesystem::path& target) {
    auto datasets = encodeArrays(record, recon, target);
    if (!datasets) return fail(std::move(datasets).error());
    Hdf5Lock lock;
    try {
        return buildImage(record, recon, *datasets, target);
    } catch (const H5::Exception& e) {
        std::string cause = lock.takeError();
        if (cause.empty()) cause = e.getDetailMsg();
        return Error::internal("cannot save " + target.string() +
                               ": building the HDF5 file failed: " + cause);
    } catch (const std::exception& e) {
        return Error::internal("cannot save " + target.string() + ": " + e.what());
    }
}

}  // namespace cup::daemon::storage
