#pragma once
// OpenEXR input and output for bnr's tools: a file is read into a map from channel name to a float
// plane, and written from named float planes. Every failure is a thrown bnr::Error whose message
// starts with the file's path.
//
// Reading:
//  - scanline and tiled files, any pixel type (HALF, FLOAT, UINT), converted to float;
//  - multi-part files: only the first part is read (ExrImage::parts says how many the file has);
//    deep parts and subsampled channels are refused (ErrorCode::Unsupported);
//  - tiled files with mipmaps / ripmaps: the full-resolution level;
//  - the image is the file's data window, its top-left pixel is (0,0) here; display window and the
//    data window's origin are kept in ExrImage for information only;
//  - the whole file is read into memory first and OpenEXR decodes from there, so a truncated or
//    corrupt file is reported as ErrorCode::IoError ("<path>: ...") and can neither crash nor
//    hang the reader (OpenEXR's Iex exceptions are caught and converted).
//
// Writing: single-part scanline file, FLOAT pixels, ZIP compression, channels named as given. The
// file is first written to a temporary file in the destination's folder and then renamed over the
// destination, so a failed or interrupted write never leaves a half-written file behind.
#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bnr/image.hpp"

namespace bnr::io {

struct ExrImage {
    int width = 0;
    int height = 0;
    std::map<std::string, std::vector<float>> channels;  // name -> width*height values, row-major

    // Information about the file read (not used when writing).
    int parts = 1;          // parts in the file; only the first was read
    int data_origin_x = 0;  // the data window's min corner in the file
    int data_origin_y = 0;

    bool has(const std::string& name) const { return channels.count(name) != 0; }
    // The plane of a channel; throws bnr::Error(InvalidInput) naming the channel if absent.
    const std::vector<float>& channel(const std::string& name) const;
    std::vector<std::string> channel_names() const;  // sorted
    std::size_t pixel_count() const { return static_cast<std::size_t>(width) * height; }

    // Adds a plane (width*height values); throws bnr::Error(InvalidArgument) on a size mismatch.
    void set(const std::string& name, std::vector<float> plane);
    // Adds the first `names.size()` channels of an image of this size as planes named `names`
    // (sets width and height if this ExrImage is still empty).
    void add(const ImageF& image, const std::vector<std::string>& names);
};

// A name or string read from a file, made safe to print: printable ASCII and well-formed UTF-8
// stay, every other byte (control characters, DEL, bytes of malformed UTF-8) becomes \xNN. Every
// message of bnr's tools that quotes a channel name passes it through this.
std::string printable(std::string_view text);

// Reads the first part of an EXR file. Throws bnr::Error(IoError) for a missing, unreadable,
// truncated or corrupt file, bnr::Error(Unsupported) for deep data or subsampled channels.
ExrImage read_exr(const std::string& path);

// Reads only the channel names and the size (cheap: no pixel data is decoded).
ExrImage read_exr_header(const std::string& path);

// Writes every channel of `image` (FLOAT, ZIP) atomically. Throws bnr::Error(InvalidArgument) for an
// empty image or a plane of the wrong size, bnr::Error(IoError) if the file cannot be written.
void write_exr(const std::string& path, const ExrImage& image);

// --- file helpers shared by the io writers and the tools ---

// Writes `bytes` to `path` through a temporary file in the same folder (".<name>.tmp-<pid>-...")
// and a rename: the destination holds the old bytes or the new ones, never a part, even when the
// process is killed. Throws bnr::Error(IoError) naming the path; the temporary file is removed on
// failure, and after a successful write the temporaries that killed writers of the same file left
// behind are removed too (those of processes still running stay).
void write_file_atomic(const std::string& path, std::string_view bytes);

// True if both paths name the same file (an existing file reached through different spellings or
// links counts as the same; for paths that do not exist yet the normalised absolute paths are
// compared).
bool same_file(const std::string& a, const std::string& b);

}  // namespace bnr::io
