// SPDX-License-Identifier: GPL-3.0-or-later
#include "mesh_reader.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace sds::tools {
namespace {

struct Builder {
  std::vector<double> xyz;
  std::vector<int> tri;

  void polygon(const std::vector<long long>& corners, const std::string& where) {
    const long long n = static_cast<long long>(xyz.size() / 3);
    for (long long c : corners)
      if (c < 0 || c >= n)
        throw Error(where + ": a face refers to vertex " + std::to_string(c) + " of " +
                    std::to_string(n));
    for (size_t i = 2; i < corners.size(); ++i) {
      tri.push_back(static_cast<int>(corners[0]));
      tri.push_back(static_cast<int>(corners[i - 1]));
      tri.push_back(static_cast<int>(corners[i]));
    }
  }
  void finish(Vertices* V, Faces* F) const {
    V->resize(static_cast<Eigen::Index>(xyz.size() / 3), 3);
    for (Eigen::Index i = 0; i < V->rows(); ++i)
      for (int c = 0; c < 3; ++c) (*V)(i, c) = xyz[3 * i + c];
    F->resize(static_cast<Eigen::Index>(tri.size() / 3), 3);
    for (Eigen::Index i = 0; i < F->rows(); ++i)
      for (int c = 0; c < 3; ++c) (*F)(i, c) = tri[3 * i + c];
  }
};

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open the mesh file \"" + path + "\"");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// Whitespace-separated tokens of the text, skipping '#' comments.
class Tokens {
 public:
  Tokens(const std::string& text, size_t from, std::string where)
      : text_(text), pos_(from), where_(std::move(where)) {}
  bool next(std::string* token) {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++pos_;
      } else {
        break;
      }
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    *token = text_.substr(start, pos_ - start);
    return true;
  }
  std::string word() {
    std::string t;
    if (!next(&t)) throw Error(where_ + ": unexpected end of file");
    return t;
  }
  double number() {
    const std::string t = word();
    try {
      size_t used = 0;
      const double x = std::stod(t, &used);
      if (used != t.size()) throw std::invalid_argument(t);
      return x;
    } catch (const std::exception&) {
      throw Error(where_ + ": \"" + t + "\" is not a number");
    }
  }

 private:
  const std::string& text_;
  size_t pos_;
  std::string where_;
};

void read_off(const std::string& text, const std::string& where, Builder* b) {
  std::istringstream lines(text);
  std::string line;
  bool header = false, counts = false;
  long long nv = 0, nf = 0, v = 0, f = 0;
  std::vector<long long> corners;
  while ((!counts || v < nv || f < nf) && std::getline(lines, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream in(line);
    if (!header) {
      std::string magic;
      if (!(in >> magic)) continue;
      if (magic.size() < 3 || magic.compare(magic.size() - 3, 3, "OFF") != 0)
        throw Error(where + ": not an OFF file (no OFF header)");
      header = true;
      counts = static_cast<bool>(in >> nv >> nf);
      continue;
    }
    std::vector<double> values;
    for (double x; in >> x;) values.push_back(x);
    if (values.empty()) continue;
    if (!counts) {
      if (values.size() < 2) throw Error(where + ": bad element counts");
      nv = static_cast<long long>(values[0]);
      nf = static_cast<long long>(values[1]);
      counts = true;
    } else if (v < nv) {
      if (values.size() < 3) throw Error(where + ": vertex " + std::to_string(v) + " is short");
      b->xyz.insert(b->xyz.end(), values.begin(), values.begin() + 3);
      ++v;
    } else {
      const long long k = static_cast<long long>(values[0]);
      if (k < 0 || static_cast<long long>(values.size()) < k + 1)
        throw Error(where + ": face " + std::to_string(f) + " is short");
      corners.assign(values.begin() + 1, values.begin() + 1 + k);
      b->polygon(corners, where);
      ++f;
    }
    if (nv < 0 || nf < 0) throw Error(where + ": negative element counts");
  }
  if (!header) throw Error(where + ": empty file");
  if (v < nv || f < nf) throw Error(where + ": the file ends before all vertices and faces");
}

void read_obj(const std::string& text, const std::string& where, Builder* b) {
  std::istringstream lines(text);
  std::string line;
  std::vector<long long> corners;
  while (std::getline(lines, line)) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "v") {
      double x, y, z;
      if (!(in >> x >> y >> z)) throw Error(where + ": bad vertex line \"" + line + "\"");
      b->xyz.insert(b->xyz.end(), {x, y, z});
    } else if (key == "f") {
      corners.clear();
      std::string item;
      const long long n = static_cast<long long>(b->xyz.size() / 3);
      while (in >> item) {
        long long index;
        try {
          index = std::stoll(item.substr(0, item.find('/')));
        } catch (const std::exception&) {
          throw Error(where + ": bad face corner \"" + item + "\"");
        }
        corners.push_back(index < 0 ? n + index : index - 1);
      }
      b->polygon(corners, where);
    }
  }
}

enum class Scalar { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

Scalar scalar_type(const std::string& name, const std::string& where) {
  if (name == "char" || name == "int8") return Scalar::Int8;
  if (name == "uchar" || name == "uint8") return Scalar::UInt8;
  if (name == "short" || name == "int16") return Scalar::Int16;
  if (name == "ushort" || name == "uint16") return Scalar::UInt16;
  if (name == "int" || name == "int32") return Scalar::Int32;
  if (name == "uint" || name == "uint32") return Scalar::UInt32;
  if (name == "float" || name == "float32") return Scalar::Float32;
  if (name == "double" || name == "float64") return Scalar::Float64;
  throw Error(where + ": unknown PLY type \"" + name + "\"");
}

int scalar_size(Scalar s) {
  switch (s) {
    case Scalar::Int8:
    case Scalar::UInt8: return 1;
    case Scalar::Int16:
    case Scalar::UInt16: return 2;
    case Scalar::Int32:
    case Scalar::UInt32:
    case Scalar::Float32: return 4;
    case Scalar::Float64: return 8;
  }
  return 1;
}

struct Property {
  std::string name;
  bool list = false;
  Scalar count = Scalar::UInt8, value = Scalar::Float32;
};
struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> properties;
};

/// Values of one PLY element record, from ASCII tokens or little-endian bytes.
class PlySource {
 public:
  PlySource(const std::string& text, size_t from, bool binary, std::string where)
      : text_(text), pos_(from), binary_(binary), tokens_(text, from, where), where_(where) {}
  double read(Scalar s) {
    if (!binary_) return tokens_.number();
    const int n = scalar_size(s);
    if (pos_ + n > text_.size()) throw Error(where_ + ": the file ends inside the data");
    unsigned char bytes[8];
    std::memcpy(bytes, text_.data() + pos_, n);
    pos_ += n;
    switch (s) {
      case Scalar::Int8: return static_cast<int8_t>(bytes[0]);
      case Scalar::UInt8: return bytes[0];
      case Scalar::Int16: return static_cast<int16_t>(bytes[0] | bytes[1] << 8);
      case Scalar::UInt16: return static_cast<uint16_t>(bytes[0] | bytes[1] << 8);
      case Scalar::Int32:
      case Scalar::UInt32:
      case Scalar::Float32: {
        uint32_t u = 0;
        for (int i = 3; i >= 0; --i) u = u << 8 | bytes[i];
        if (s == Scalar::Int32) return static_cast<int32_t>(u);
        if (s == Scalar::UInt32) return u;
        float f;
        std::memcpy(&f, &u, 4);
        return f;
      }
      case Scalar::Float64: {
        uint64_t u = 0;
        for (int i = 7; i >= 0; --i) u = u << 8 | bytes[i];
        double d;
        std::memcpy(&d, &u, 8);
        return d;
      }
    }
    return 0;
  }

 private:
  const std::string& text_;
  size_t pos_;
  bool binary_;
  Tokens tokens_;
  std::string where_;
};

void read_ply(const std::string& text, const std::string& where, Builder* b) {
  const size_t end = text.find("end_header");
  if (text.compare(0, 3, "ply") != 0 || end == std::string::npos)
    throw Error(where + ": not a PLY file (no ply header)");
  std::istringstream header(text.substr(0, end));
  std::string line;
  std::vector<Element> elements;
  bool binary = false;
  while (std::getline(header, line)) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "format") {
      std::string format;
      in >> format;
      if (format == "binary_little_endian")
        binary = true;
      else if (format != "ascii")
        throw Error(where + ": PLY format \"" + format +
                    "\" is not supported (use ascii or binary_little_endian)");
    } else if (key == "element") {
      Element e;
      in >> e.name >> e.count;
      if (e.count < 0) throw Error(where + ": negative element count");
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) throw Error(where + ": property before any element");
      Property p;
      std::string type;
      in >> type;
      if (type == "list") {
        std::string count, value;
        in >> count >> value >> p.name;
        p.list = true;
        p.count = scalar_type(count, where);
        p.value = scalar_type(value, where);
      } else {
        p.value = scalar_type(type, where);
        in >> p.name;
      }
      elements.back().properties.push_back(p);
    }
  }
  size_t data = end + std::strlen("end_header");
  if (data < text.size() && text[data] == '\r') ++data;
  if (data < text.size() && text[data] == '\n') ++data;
  PlySource source(text, data, binary, where);
  std::vector<long long> corners;
  for (const Element& e : elements) {
    int axis_of[3] = {-1, -1, -1};
    int face_list = -1;
    for (size_t p = 0; p < e.properties.size(); ++p) {
      const std::string& n = e.properties[p].name;
      if (n == "x") axis_of[0] = static_cast<int>(p);
      if (n == "y") axis_of[1] = static_cast<int>(p);
      if (n == "z") axis_of[2] = static_cast<int>(p);
      if (e.properties[p].list && (n == "vertex_indices" || n == "vertex_index"))
        face_list = static_cast<int>(p);
    }
    if (e.name == "vertex" && (axis_of[0] < 0 || axis_of[1] < 0 || axis_of[2] < 0))
      throw Error(where + ": the vertex element has no x, y and z");
    for (long long r = 0; r < e.count; ++r) {
      double xyz[3] = {0, 0, 0};
      for (size_t p = 0; p < e.properties.size(); ++p) {
        const Property& prop = e.properties[p];
        if (prop.list) {
          const double k = source.read(prop.count);
          if (k < 0 || k > 1e6) throw Error(where + ": bad list length");
          corners.clear();
          for (int i = 0; i < static_cast<int>(k); ++i)
            corners.push_back(static_cast<long long>(source.read(prop.value)));
          if (e.name == "face" && static_cast<int>(p) == face_list) b->polygon(corners, where);
        } else {
          const double x = source.read(prop.value);
          for (int a = 0; a < 3; ++a)
            if (axis_of[a] == static_cast<int>(p)) xyz[a] = x;
        }
      }
      if (e.name == "vertex") b->xyz.insert(b->xyz.end(), xyz, xyz + 3);
    }
  }
}

}  // namespace

void read_mesh(const std::string& path, Vertices* V, Faces* F) {
  std::string ext = path.substr(
      path.find_last_of('.') == std::string::npos ? path.size() : path.find_last_of('.') + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const std::string text = read_all(path);
  const std::string where = "\"" + path + "\"";
  Builder b;
  if (ext == "off")
    read_off(text, where, &b);
  else if (ext == "obj")
    read_obj(text, where, &b);
  else if (ext == "ply")
    read_ply(text, where, &b);
  else
    throw Error(where + ": unknown mesh format (use .off, .obj or .ply)");
  b.finish(V, F);
}

}  // namespace sds::tools
