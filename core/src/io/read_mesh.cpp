// SPDX-License-Identifier: MIT
// read_mesh(): format detection (by content, then by extension) and the dispatch to a reader.
// Every reader works on the whole file held in memory, parses numbers with std::from_chars and
// never reserves memory from an unchecked header count.
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <string_view>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "file_bytes.h"
#include "mesh_builder.h"
#include "ply_format.h"
#include "readers.h"

namespace bluenoise {

namespace detail {

std::string lower_extension(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = ascii_lower(c);
  return ext;
}

}  // namespace detail

namespace {

using detail::fail;
using detail::is_binary_stl_size;
using detail::LineScanner;
using detail::lower_extension;
using detail::read_whole_file;
using detail::starts_with_solid;
using detail::take_token;

bool looks_like_off(std::string_view bytes) {
  LineScanner lines(bytes.substr(0, 4096));
  std::string_view line;
  if (!lines.next_content(line)) return false;
  const std::string_view kw = take_token(line);
  return kw.size() >= 3 && kw.size() <= 8 && kw.substr(kw.size() - 3) == "OFF";
}

bool looks_like_obj(std::string_view bytes) {
  LineScanner lines(bytes.substr(0, 1 << 16));
  std::string_view line;
  while (lines.next(line)) {
    const std::string_view kw = take_token(line);
    if (kw == "v" || kw == "f" || kw == "vn" || kw == "vt") return true;
  }
  return false;
}

MeshFormat detect_format(std::string_view bytes, const std::string& name) {
  if (bytes.size() >= 4 && bytes.substr(0, 3) == "ply" && (bytes[3] == '\n' || bytes[3] == '\r'))
    return MeshFormat::Ply;
  if (looks_like_off(bytes)) return MeshFormat::Off;
  if (is_binary_stl_size(bytes) || starts_with_solid(bytes)) return MeshFormat::Stl;
  const std::string ext = lower_extension(name);
  if (ext == ".off") return MeshFormat::Off;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".stl") return MeshFormat::Stl;
  if (looks_like_obj(bytes)) return MeshFormat::Obj;
  fail(name, "", "unrecognised mesh format (expected OFF, OBJ, PLY or STL)");
}

LoadedMesh parse(const std::string& bytes, const std::string& name) {
  if (bytes.empty()) fail(name, "", "the file is empty");
  const std::string_view text(bytes);
  switch (detect_format(text, name)) {
    case MeshFormat::Off:
      return detail::read_off(text, name);
    case MeshFormat::Obj:
      return detail::read_obj(text, name);
    case MeshFormat::Ply:
      return detail::read_ply(text, name);
    case MeshFormat::Stl:
      return detail::read_stl(text, name);
  }
  fail(name, "", "unrecognised mesh format");
}

LoadedMesh parse_guarded(const std::string& bytes, const std::string& name) {
  try {
    return parse(bytes, name);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    fail(name, "", "out of memory while reading (corrupt counts or file too large)");
  } catch (const std::exception& e) {
    fail(name, "", std::string("cannot be parsed: ") + e.what());
  } catch (...) {
    fail(name, "", "cannot be parsed");
  }
}

}  // namespace

LoadedMesh read_mesh(const std::filesystem::path& path) {
  std::string bytes = read_whole_file(path);
  return parse_guarded(bytes, path.string());
}

LoadedMesh read_mesh_from_memory(const std::string& bytes, const std::string& name) {
  return parse_guarded(bytes, name);
}

}  // namespace bluenoise
