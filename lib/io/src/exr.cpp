#include "bnr/io/exr.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <new>
#include <random>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfTileDescription.h>

#include "bnr/error.hpp"

namespace bnr::io {

namespace fs = std::filesystem;

namespace {

// Largest image the reader accepts: 2^30 float values over all channels (4 GiB). A corrupt header
// with an absurd data window is refused before anything is allocated.
constexpr std::uint64_t kMaxValues = std::uint64_t{1} << 30;
constexpr int kMaxDimension = 1 << 20;
// Values decoded per band of rows (16 MiB of floats) when reading pixels.
constexpr std::int64_t kBandValues = std::int64_t{1} << 22;

[[noreturn]] void io_error(const std::string& path, const std::string& what) {
    throw Error(ErrorCode::IoError, path + ": " + what);
}

// OpenEXR reads from this in-memory copy of the file: every read past the end throws instead of
// touching the file system again, so truncated files end in an exception.
class MemoryIStream final : public Imf::IStream {
public:
    MemoryIStream(const std::string& name, const std::vector<char>& data)
        : Imf::IStream(name.c_str()), data_(data) {}

    bool read(char c[], int n) override {
        if (n < 0 || static_cast<std::uint64_t>(n) > data_.size() - pos_) {
            pos_ = data_.size();
            throw Iex::InputExc("unexpected end of file (the file is truncated)");
        }
        std::memcpy(c, data_.data() + pos_, static_cast<std::size_t>(n));
        pos_ += static_cast<std::uint64_t>(n);
        return pos_ < data_.size();
    }
    std::uint64_t tellg() override { return pos_; }
    void seekg(std::uint64_t pos) override {
        if (pos > data_.size()) throw Iex::InputExc("seek past the end of the file (the file is truncated)");
        pos_ = pos;
    }
    void clear() override {}

private:
    const std::vector<char>& data_;
    std::uint64_t pos_ = 0;
};

class MemoryOStream final : public Imf::OStream {
public:
    explicit MemoryOStream(const std::string& name) : Imf::OStream(name.c_str()) {}
    void write(const char c[], int n) override {
        if (n <= 0) return;
        const std::size_t end = static_cast<std::size_t>(pos_) + static_cast<std::size_t>(n);
        if (end > data_.size()) data_.resize(end);
        std::memcpy(data_.data() + pos_, c, static_cast<std::size_t>(n));
        pos_ = end;
    }
    std::uint64_t tellp() override { return pos_; }
    void seekp(std::uint64_t pos) override { pos_ = pos; }
    const std::string& data() const { return data_; }

private:
    std::string data_;
    std::uint64_t pos_ = 0;
};

std::vector<char> read_whole_file(const std::string& path) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) {
        if (ec && ec != std::errc::no_such_file_or_directory) io_error(path, "cannot open: " + ec.message());
        io_error(path, "no such file");
    }
    if (fs::is_directory(st)) io_error(path, "is a directory, not an EXR file");
    if (!fs::is_regular_file(st)) io_error(path, "is not a regular file");

    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) io_error(path, std::string("cannot open: ") + std::strerror(errno));
    std::vector<char> data;
    char buffer[1 << 16];
    for (;;) {
        const std::size_t got = std::fread(buffer, 1, sizeof buffer, f);
        data.insert(data.end(), buffer, buffer + got);
        if (got < sizeof buffer) break;
    }
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) io_error(path, "read error");
    if (data.empty()) io_error(path, "the file is empty");
    if (data.size() < 4 || static_cast<unsigned char>(data[0]) != 0x76 ||
        static_cast<unsigned char>(data[1]) != 0x2f || static_cast<unsigned char>(data[2]) != 0x31 ||
        static_cast<unsigned char>(data[3]) != 0x01)
        io_error(path, "not an OpenEXR file (bad magic number)");
    return data;
}

// Walks the header attributes (name, type, size, value) before OpenEXR does, so that an attribute
// claiming more bytes than the file has left is refused here: OpenEXR would allocate the claimed
// size first (found by fuzzing: a 112-byte file whose one attribute claimed 1.5 GiB).
// The bytes OpenEXR 3.1 reads for an attribute value of `type` starting at `pos` (its size field
// is `size`): fixed for the plain types, parsed for a channel list (entries up to an empty name) and
// a preview image (its width and height give the pixels), the size field for the rest.
std::uint64_t value_length(const std::string& type, const std::vector<char>& data, std::size_t pos, std::uint64_t size) {
    static const std::pair<const char*, std::uint64_t> fixed[] = {
        {"box2i", 16}, {"box2f", 16}, {"compression", 1}, {"lineOrder", 1}, {"envmap", 1}, {"deepImageState", 1},
        {"float", 4}, {"int", 4}, {"double", 8}, {"v2i", 8}, {"v2f", 8}, {"v2d", 16}, {"v3i", 12}, {"v3f", 12},
        {"v3d", 24}, {"m33f", 36}, {"m44f", 64}, {"m33d", 72}, {"m44d", 128}, {"chromaticities", 32},
        {"keycode", 28}, {"rational", 8}, {"timecode", 8}, {"tiledesc", 9}};
    for (const auto& [name, length] : fixed)
        if (type == name) return length;
    if (type == "chlist") {
        std::size_t p = pos;
        for (;;) {
            if (p >= data.size()) return data.size() - pos + 1;  // runs past the end
            if (data[p] == 0) return p + 1 - pos;
            while (p < data.size() && data[p] != 0) ++p;
            p += 1 + 16;  // the name's zero, then type, linear, reserved, x and y sampling
        }
    }
    if (type == "preview") {
        if (data.size() - pos < 8) return 8;
        std::uint32_t w = 0, h = 0;
        std::memcpy(&w, data.data() + pos, 4);
        std::memcpy(&h, data.data() + pos + 4, 4);
        return 8 + std::uint64_t{w} * h * 4;
    }
    return size;
}

void check_attribute_sizes(const std::string& path, const std::vector<char>& data) {
    std::size_t pos = 8;  // magic number and version
    if (data.size() < pos) io_error(path, "the file ends inside its version field (truncated)");
    std::uint32_t version = 0;
    std::memcpy(&version, data.data() + 4, 4);  // OpenEXR files are little-endian, as this machine
    const bool multi_part = (version & 0x1000u) != 0;
    auto read_string = [&](const char* what) {
        const std::size_t start = pos;
        while (pos < data.size() && data[pos] != 0 && pos - start < 256) ++pos;
        if (pos >= data.size() || data[pos] != 0)
            io_error(path, std::string("the header ends inside an attribute's ") + what + " (truncated or corrupt)");
        return std::string(data.data() + start, pos++ - start);
    };
    for (;;) {  // one header; a multi-part file's list of headers ends with an empty one
        if (pos >= data.size()) io_error(path, "the file ends inside its header (truncated)");
        if (multi_part && data[pos] == 0) return;
        while (data[pos] != 0) {
            const std::string name = read_string("name");
            const std::string type = read_string("type");
            if (data.size() - pos < 4) io_error(path, "the header ends inside attribute '" + printable(name) + "'");
            std::int32_t size = 0;
            std::memcpy(&size, data.data() + pos, 4);
            pos += 4;
            if (size < 0 || static_cast<std::uint64_t>(size) > data.size() - pos)
                io_error(path, "header attribute '" + printable(name) + "' claims " + std::to_string(size) +
                                   " bytes, more than the " + std::to_string(data.size() - pos) +
                                   " left in the file (truncated or corrupt)");
            // OpenEXR reads a typed value by its type, not by the size field, so a size that does not
            // match the type would put its reading elsewhere than ours: follow the type where it
            // fixes the length (found by fuzzing: a short channel list, then a 1.6 GiB "attribute").
            const std::uint64_t length = value_length(type, data, pos, static_cast<std::uint64_t>(size));
            if (length > data.size() - pos)
                io_error(path, "header attribute '" + printable(name) + "' of type '" + printable(type) +
                                   "' needs " + std::to_string(length) + " bytes, more than the " +
                                   std::to_string(data.size() - pos) + " left in the file (truncated or corrupt)");
            pos += static_cast<std::size_t>(length);
            if (pos >= data.size()) io_error(path, "the file ends inside its header (truncated)");
        }
        ++pos;  // the header's terminating zero
        if (!multi_part) return;
    }
}

// Rows of one chunk (a scanline block or a row of tiles): how OpenEXR groups the rows it compresses
// together (the compressions' line counts, from the OpenEXR file layout).
std::int64_t rows_per_chunk(const Imf::Header& header) {
    if (header.hasTileDescription()) return std::max(1u, header.tileDescription().ySize);
    switch (header.compression()) {
        case Imf::NO_COMPRESSION:
        case Imf::RLE_COMPRESSION:
        case Imf::ZIPS_COMPRESSION: return 1;
        case Imf::ZIP_COMPRESSION:
        case Imf::PXR24_COMPRESSION: return 16;
        case Imf::PIZ_COMPRESSION:
        case Imf::B44_COMPRESSION:
        case Imf::B44A_COMPRESSION:
        case Imf::DWAA_COMPRESSION: return 32;
        default: return 256;  // DWAB and anything newer: the most rows a chunk holds (fewest chunks)
    }
}

// Refuses, before anything is allocated, a header whose image cannot fit in the file: every chunk
// takes at least its offset-table entry and its own header (scanline: row and size, 8 bytes; tile:
// four coordinates and size, 20 bytes), and uncompressed pixels take their full size.
void check_the_file_can_hold(const std::string& path, const Imf::Header& header, std::size_t file_bytes,
                             std::int64_t w, std::int64_t h) {
    const bool tiled = header.hasTileDescription();
    std::uint64_t chunks = 0;
    if (tiled) {
        const Imf::TileDescription& td = header.tileDescription();
        const std::uint64_t tx = (static_cast<std::uint64_t>(w) + std::max(1u, td.xSize) - 1) / std::max(1u, td.xSize);
        const std::uint64_t ty = (static_cast<std::uint64_t>(h) + std::max(1u, td.ySize) - 1) / std::max(1u, td.ySize);
        chunks = tx * ty;  // the full-resolution level alone
    } else {
        const std::uint64_t rows = static_cast<std::uint64_t>(rows_per_chunk(header));
        chunks = (static_cast<std::uint64_t>(h) + rows - 1) / rows;
    }
    std::uint64_t needed = chunks * (8 + (tiled ? 20 : 8));
    if (header.compression() == Imf::NO_COMPRESSION) {
        std::uint64_t pixel_bytes = 0;
        for (auto it = header.channels().begin(); it != header.channels().end(); ++it)
            pixel_bytes += it.channel().type == Imf::HALF ? 2 : 4;
        needed += pixel_bytes * static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
    }
    // OpenEXR decodes a chunk into a buffer of its rows (a scanline block or a tile): a huge width
    // in a tiny file would make it allocate that first (found by fuzzing: 784 MiB for a 1232-byte
    // PIZ file). A tiled file read by scanlines also gets, per channel, a cache of one row of tiles
    // across the whole data window in the type we read (float): a wide window of a few tall tiles
    // asks for that much from a few hundred bytes (found by fuzzing: 1 GiB). The larger of the
    // two, counted at 4 bytes per value, is refused where it is over 256 MiB and over 1024 times
    // the file.
    std::uint64_t value_count = 0;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) ++value_count;
    const std::uint64_t chunk_w =
        tiled ? std::max<std::uint64_t>(static_cast<std::uint64_t>(w), header.tileDescription().xSize)
              : static_cast<std::uint64_t>(w);
    // OpenEXR sizes its line buffers for a whole chunk's rows, even when the image has fewer.
    const std::uint64_t chunk_h = static_cast<std::uint64_t>(rows_per_chunk(header));
    // In double: a 2^31-wide window of 2^32-row tiles overflows 64 bits.
    const double chunk_bytes = static_cast<double>(chunk_w) * static_cast<double>(chunk_h) * 4.0 *
                               static_cast<double>(value_count);
    if (chunk_bytes > 256.0 * 1024 * 1024 && chunk_bytes / 1024 > static_cast<double>(file_bytes))
        io_error(path, "one " + std::string(tiled ? "row of tiles" : "chunk") + " of the image (" +
                           std::to_string(chunk_w) + " x " + std::to_string(chunk_h) + " pixels) would take " +
                           std::to_string(static_cast<long long>(std::min(chunk_bytes / (1024 * 1024), 1e18))) +
                           " MiB to decode, from a file of " +
                           std::to_string(file_bytes) + " bytes (corrupt?)");
    if (needed > file_bytes)
        io_error(path, "the header claims " + std::to_string(w) + " x " + std::to_string(h) + " pixels in " +
                           std::to_string(chunks) + (tiled ? " tiles" : " chunks") + ", which need at least " +
                           std::to_string(needed) + " bytes, but the file holds " + std::to_string(file_bytes) +
                           " (truncated or corrupt)");
}

ExrImage read_impl(const std::string& path, bool pixels) {
    try {
        const std::vector<char> data = read_whole_file(path);
        check_attribute_sizes(path, data);
        MemoryIStream stream(path, data);
        Imf::MultiPartInputFile file(stream);
        if (file.parts() < 1) io_error(path, "the file has no parts");
        const Imf::Header& header = file.header(0);
        if (header.hasType() && Imf::isDeepData(header.type()))
            throw Error(ErrorCode::Unsupported, path + ": deep EXR data is not supported");

        const Imath::Box2i dw = header.dataWindow();
        const std::int64_t w64 = std::int64_t{dw.max.x} - dw.min.x + 1;
        const std::int64_t h64 = std::int64_t{dw.max.y} - dw.min.y + 1;
        if (w64 < 1 || h64 < 1 || w64 > kMaxDimension || h64 > kMaxDimension)
            io_error(path, "invalid data window (" + std::to_string(w64) + " x " + std::to_string(h64) + ")");

        ExrImage image;
        image.width = static_cast<int>(w64);
        image.height = static_cast<int>(h64);
        image.parts = file.parts();
        image.data_origin_x = dw.min.x;
        image.data_origin_y = dw.min.y;

        const Imf::ChannelList& list = header.channels();
        std::uint64_t count = 0;
        for (auto it = list.begin(); it != list.end(); ++it) {
            const Imf::Channel& c = it.channel();
            if (c.xSampling != 1 || c.ySampling != 1)
                throw Error(ErrorCode::Unsupported,
                            path + ": channel '" + printable(it.name()) + "' is subsampled (" + std::to_string(c.xSampling) +
                                " x " + std::to_string(c.ySampling) + "); subsampled channels are not supported");
            ++count;
        }
        if (count == 0) io_error(path, "the file has no channels");
        if (count * static_cast<std::uint64_t>(w64) * static_cast<std::uint64_t>(h64) > kMaxValues)
            io_error(path, "image too large (" + std::to_string(w64) + " x " + std::to_string(h64) + " x " +
                               std::to_string(count) + " channels)");
        if (!pixels) {
            for (auto it = list.begin(); it != list.end(); ++it) image.channels[it.name()];
            return image;
        }

        check_the_file_can_hold(path, header, data.size(), w64, h64);

        // Decoded in bands of rows, each plane growing as its rows arrive: resident memory follows
        // the data actually decoded, so a header that claims more than the file holds fails at the first
        // missing chunk instead of after allocating the whole claimed image.
        const std::int64_t chunk_rows = rows_per_chunk(header);
        const std::int64_t rows_wanted =
            std::max<std::int64_t>(1, kBandValues / (w64 * static_cast<std::int64_t>(count)));
        const std::int64_t band_rows = chunk_rows * std::max<std::int64_t>(1, rows_wanted / chunk_rows);
        const std::size_t xs = sizeof(float);
        const std::size_t ys = sizeof(float) * static_cast<std::size_t>(w64);
        // Reserved where the file can plausibly hold the image (at most 64 times compressed), so that
        // the planes are not copied as they grow; otherwise they grow with the rows actually decoded
        // (found by fuzzing: a data window that reserved 4 GiB in a 521-byte file).
        const std::uint64_t image_bytes = count * static_cast<std::uint64_t>(w64) * static_cast<std::uint64_t>(h64) * 4;
        if (image_bytes / 64 <= data.size())
            for (auto it = list.begin(); it != list.end(); ++it) image.channels[it.name()].reserve(image.pixel_count());
        Imf::InputPart part(file, 0);
        for (std::int64_t y0 = dw.min.y; y0 <= dw.max.y; y0 += band_rows) {
            const std::int64_t y1 = std::min<std::int64_t>(dw.max.y, y0 + band_rows - 1);
            const std::size_t values = static_cast<std::size_t>(y1 - dw.min.y + 1) * static_cast<std::size_t>(w64);
            Imf::FrameBuffer fb;
            for (auto it = list.begin(); it != list.end(); ++it) {
                std::vector<float>& plane = image.channels[it.name()];
                plane.resize(values, 0.0f);
                fb.insert(it.name(), Imf::Slice::Make(Imf::FLOAT, plane.data(), dw, xs, ys));
            }
            part.setFrameBuffer(fb);
            part.readPixels(static_cast<int>(y0), static_cast<int>(y1));
        }
        return image;
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        io_error(path, "out of memory while reading (corrupt header?)");
    } catch (const std::exception& e) {
        io_error(path, std::string("cannot read EXR: ") + e.what());
    } catch (...) {
        io_error(path, "cannot read EXR: unknown error");
    }
}

std::string errno_text() { return std::strerror(errno); }

// A writer killed between creating its temporary file and the rename (SIGKILL, a power cut) leaves
// ".<name>.tmp-<pid>-..." behind. After a successful write of <name>, those of processes that no
// longer exist are removed; a live process's (another writer of the same file) is left alone.
void remove_stale_temporaries(const fs::path& dir, const std::string& name) {
    const std::string prefix = "." + name + ".tmp-";
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string entry = it->path().filename().string();
        if (entry.rfind(prefix, 0) != 0) continue;
        const std::size_t dash = entry.find('-', prefix.size());
        if (dash == std::string::npos || dash == prefix.size()) continue;
        const std::string digits = entry.substr(prefix.size(), dash - prefix.size());
        if (digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
        const pid_t pid = static_cast<pid_t>(std::stol(digits));
        if (pid == ::getpid() || pid <= 0) continue;
        if (::kill(pid, 0) == 0 || errno != ESRCH) continue;  // alive, or not ours to judge
        std::error_code ignored;
        fs::remove(it->path(), ignored);
    }
}

}  // namespace

const std::vector<float>& ExrImage::channel(const std::string& name) const {
    auto it = channels.find(name);
    if (it == channels.end()) throw Error(ErrorCode::InvalidInput, "no channel '" + printable(name) + "'");
    return it->second;
}

std::vector<std::string> ExrImage::channel_names() const {
    std::vector<std::string> names;
    names.reserve(channels.size());
    for (const auto& [name, plane] : channels) names.push_back(name);
    return names;
}

void ExrImage::set(const std::string& name, std::vector<float> plane) {
    if (name.empty()) throw Error(ErrorCode::InvalidArgument, "EXR channel names must not be empty");
    if (plane.size() != pixel_count())
        throw Error(ErrorCode::InvalidArgument, "channel '" + printable(name) + "' has " + std::to_string(plane.size()) +
                                                    " values, the image has " + std::to_string(pixel_count()) +
                                                    " pixels");
    channels[name] = std::move(plane);
}

void ExrImage::add(const ImageF& image, const std::vector<std::string>& names) {
    if (channels.empty() && width == 0 && height == 0) {
        width = image.width;
        height = image.height;
    }
    if (image.width != width || image.height != height)
        throw Error(ErrorCode::InvalidArgument, "image of " + std::to_string(image.width) + " x " +
                                                    std::to_string(image.height) + " added to an EXR of " +
                                                    std::to_string(width) + " x " + std::to_string(height));
    if (static_cast<int>(names.size()) > image.channels)
        throw Error(ErrorCode::InvalidArgument, "image has " + std::to_string(image.channels) + " channels, " +
                                                    std::to_string(names.size()) + " names given");
    if (image.data.size() != image.pixel_count() * static_cast<std::size_t>(image.channels))
        throw Error(ErrorCode::InvalidArgument, "image data size does not match its dimensions");
    for (std::size_t c = 0; c < names.size(); ++c) {
        std::vector<float> plane(pixel_count());
        for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = image.data[i * image.channels + c];
        set(names[c], std::move(plane));
    }
}

std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    const auto* b = reinterpret_cast<const unsigned char*>(text.data());
    const std::size_t n = text.size();
    auto escape = [&](unsigned char c) {
        static const char* hex = "0123456789abcdef";
        out += "\\x";
        out += hex[c >> 4];
        out += hex[c & 15];
    };
    for (std::size_t i = 0; i < n;) {
        const unsigned char c = b[i];
        if (c >= 0x20 && c < 0x7f) {
            out += static_cast<char>(c);
            ++i;
            continue;
        }
        // A well-formed UTF-8 sequence of 2-4 bytes (no overlongs, no surrogates, <= U+10FFFF),
        // not a C1 control character.
        std::size_t len = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
        bool ok = len > 0 && i + len <= n;
        for (std::size_t k = 1; ok && k < len; ++k) ok = (b[i + k] & 0xc0) == 0x80;
        if (ok && len == 3) ok = !(c == 0xe0 && b[i + 1] < 0xa0) && !(c == 0xed && b[i + 1] >= 0xa0);
        if (ok && len == 4) ok = !(c == 0xf0 && b[i + 1] < 0x90) && !(c == 0xf4 && b[i + 1] >= 0x90);
        if (ok && len == 2) ok = !(c == 0xc2 && b[i + 1] < 0xa0);  // U+0080-U+009F: C1 controls
        if (ok) {
            out.append(text.substr(i, len));
            i += len;
        } else {
            escape(c);
            ++i;
        }
    }
    return out;
}

ExrImage read_exr(const std::string& path) { return read_impl(path, true); }

ExrImage read_exr_header(const std::string& path) { return read_impl(path, false); }

void write_exr(const std::string& path, const ExrImage& image) {
    if (image.width < 1 || image.height < 1 || image.channels.empty())
        throw Error(ErrorCode::InvalidArgument, path + ": nothing to write (empty image)");
    for (const auto& [name, plane] : image.channels) {
        if (name.empty()) throw Error(ErrorCode::InvalidArgument, path + ": EXR channel names must not be empty");
        if (name.size() > 255)
            throw Error(ErrorCode::InvalidArgument, path + ": channel name longer than 255 characters");
        if (plane.size() != image.pixel_count())
            throw Error(ErrorCode::InvalidArgument, path + ": channel '" + printable(name) + "' has " +
                                                        std::to_string(plane.size()) + " values, expected " +
                                                        std::to_string(image.pixel_count()));
    }
    std::string bytes;
    try {
        Imf::Header header(image.width, image.height);
        header.compression() = Imf::ZIP_COMPRESSION;
        Imf::FrameBuffer fb;
        const std::size_t xs = sizeof(float);
        const std::size_t ys = sizeof(float) * static_cast<std::size_t>(image.width);
        for (const auto& [name, plane] : image.channels) {
            header.channels().insert(name, Imf::Channel(Imf::FLOAT));
            fb.insert(name, Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(plane.data())), xs, ys));
        }
        MemoryOStream stream(path);
        {
            Imf::OutputFile out(stream, header);
            out.setFrameBuffer(fb);
            out.writePixels(image.height);
        }
        bytes = stream.data();
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        io_error(path, std::string("cannot encode EXR: ") + e.what());
    }
    write_file_atomic(path, bytes);
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
    if (path.empty()) throw Error(ErrorCode::IoError, "empty output path");
    const fs::path target(path);
    std::error_code ec;
    if (fs::is_directory(target, ec)) io_error(path, "is a directory");
    fs::path dir = target.parent_path();
    if (dir.empty()) dir = ".";
    if (!fs::is_directory(dir, ec)) io_error(path, "the folder '" + dir.string() + "' does not exist");

    static std::atomic<unsigned> counter{0};
    std::random_device rd;
    const std::string base = "." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-";
    std::string tmp;
    int fd = -1;
    for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
        tmp = (dir / (base + std::to_string(counter++) + "-" + std::to_string(rd() % 100000u))).string();
        fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd < 0 && errno != EEXIST) io_error(path, "cannot create a temporary file in '" + dir.string() + "': " + errno_text());
    }
    if (fd < 0) io_error(path, "cannot create a temporary file in '" + dir.string() + "'");

    const char* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            const std::string why = errno_text();
            ::close(fd);
            ::unlink(tmp.c_str());
            io_error(path, "write failed: " + why);
        }
        p += n;
        left -= static_cast<std::size_t>(n);
    }
    if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
        const std::string why = errno_text();
        ::close(fd);
        ::unlink(tmp.c_str());
        io_error(path, "write failed: " + why);
    }
    if (::close(fd) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        io_error(path, "write failed: " + why);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        io_error(path, "cannot rename the temporary file into place: " + why);
    }
    remove_stale_temporaries(dir, target.filename().string());
}

bool same_file(const std::string& a, const std::string& b) {
    std::error_code ec1, ec2;
    if (fs::exists(a, ec1) && fs::exists(b, ec2)) {
        std::error_code ec;
        const bool eq = fs::equivalent(a, b, ec);
        if (!ec) return eq;
    }
    std::error_code ec;
    const fs::path pa = fs::weakly_canonical(fs::absolute(a, ec), ec);
    const fs::path pb = fs::weakly_canonical(fs::absolute(b, ec), ec);
    return pa.lexically_normal() == pb.lexically_normal();
}

}  // namespace bnr::io
