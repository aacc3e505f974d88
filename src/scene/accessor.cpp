#include "scene/accessor.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <tiny_gltf.h>

#include "dsr/error.hpp"

namespace dsr {
namespace {

int component_size(int component_type) {
  switch (component_type) {
  case TINYGLTF_COMPONENT_TYPE_BYTE:
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
  case TINYGLTF_COMPONENT_TYPE_SHORT:
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
  case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
  default: return 0;
  }
}

int component_count(int type) {
  switch (type) {
  case TINYGLTF_TYPE_SCALAR: return 1;
  case TINYGLTF_TYPE_VEC2: return 2;
  case TINYGLTF_TYPE_VEC3: return 3;
  case TINYGLTF_TYPE_VEC4: return 4;
  default: return 0; // matrices are not vertex attributes dsr reads
  }
}

// glTF 2.0 §3.11: normalized integer to float.
float decode_component(const unsigned char *p, int component_type, bool normalized) {
  switch (component_type) {
  case TINYGLTF_COMPONENT_TYPE_BYTE: {
    int8_t v;
    std::memcpy(&v, p, 1);
    return normalized ? std::max(float(v) / 127.0f, -1.0f) : float(v);
  }
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? float(*p) / 255.0f : float(*p);
  case TINYGLTF_COMPONENT_TYPE_SHORT: {
    int16_t v;
    std::memcpy(&v, p, 2);
    return normalized ? std::max(float(v) / 32767.0f, -1.0f) : float(v);
  }
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
    uint16_t v;
    std::memcpy(&v, p, 2);
    return normalized ? float(v) / 65535.0f : float(v);
  }
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return float(v);
  }
  default: {
    float v;
    std::memcpy(&v, p, 4);
    return v;
  }
  }
}

uint32_t decode_index(const unsigned char *p, int component_type) {
  switch (component_type) {
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return *p;
  case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
    uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  default: {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }
  }
}

// A validated view of `count` elements of `element_size` bytes, `stride` apart.
struct ElementSpan {
  const unsigned char *data = nullptr;
  size_t stride = 0;
};

ElementSpan checked_span(const tinygltf::Model &model, int view_index, uint64_t byte_offset, uint64_t count,
                         uint64_t element_size, bool allow_stride, const std::string &where) {
  if (view_index < 0 || size_t(view_index) >= model.bufferViews.size())
    throw Error(where, "bufferView " + std::to_string(view_index) + " does not exist");
  const auto &view = model.bufferViews[size_t(view_index)];
  const std::string view_where = where + " (bufferViews[" + std::to_string(view_index) + "])";
  if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size())
    throw Error(view_where, "buffer " + std::to_string(view.buffer) + " does not exist");
  const auto &buffer = model.buffers[size_t(view.buffer)];
  if (view.byteOffset > buffer.data.size() || view.byteLength > buffer.data.size() - view.byteOffset)
    throw Error(view_where, "byteOffset " + std::to_string(view.byteOffset) + " + byteLength " +
                                std::to_string(view.byteLength) + " overruns buffer " + std::to_string(view.buffer) +
                                " of " + std::to_string(buffer.data.size()) + " bytes");
  uint64_t stride = element_size;
  if (allow_stride && view.byteStride != 0) {
    if (view.byteStride < element_size)
      throw Error(view_where, "byteStride " + std::to_string(view.byteStride) + " is smaller than the element size " +
                                  std::to_string(element_size));
    stride = view.byteStride;
  }
  const uint64_t length = view.byteLength;
  // byte_offset + stride * (count - 1) + element_size <= length, without overflow.
  const bool fits = count == 0 || (byte_offset <= length && element_size <= length - byte_offset &&
                                   (count - 1) <= (length - byte_offset - element_size) / stride);
  if (!fits)
    throw Error(where, std::to_string(count) + " elements of " + std::to_string(element_size) + " bytes at offset " +
                           std::to_string(byte_offset) + " overrun bufferView " + std::to_string(view_index) + " of " +
                           std::to_string(length) + " bytes");
  return {buffer.data.data() + view.byteOffset + byte_offset, size_t(stride)};
}

// Calls write(target_index, value_bytes) for each sparse substitution, after validating it.
template <typename Write>
void apply_sparse(const tinygltf::Model &model, const tinygltf::Accessor &acc, uint64_t element_size,
                  const std::string &where, Write write) {
  if (!acc.sparse.isSparse) return;
  const auto &sp = acc.sparse;
  if (sp.count < 1 || uint64_t(sp.count) > acc.count)
    throw Error(where, "sparse.count " + std::to_string(sp.count) + " is not in [1, count]");
  const int itype = sp.indices.componentType;
  if (itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      itype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    throw Error(where, "sparse.indices.componentType " + std::to_string(itype) + " is not an unsigned integer");
  if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0) throw Error(where, "sparse byteOffset is negative");
  const auto isize = uint64_t(component_size(itype));
  const ElementSpan idx = checked_span(model, sp.indices.bufferView, uint64_t(sp.indices.byteOffset),
                                       uint64_t(sp.count), isize, false, where + " sparse.indices");
  const ElementSpan val = checked_span(model, sp.values.bufferView, uint64_t(sp.values.byteOffset), uint64_t(sp.count),
                                       element_size, false, where + " sparse.values");
  for (size_t i = 0; i < size_t(sp.count); ++i) {
    const uint32_t target = decode_index(idx.data + i * isize, itype);
    if (target >= acc.count)
      throw Error(where, "sparse index " + std::to_string(target) + " is out of range (count " +
                             std::to_string(acc.count) + ")");
    write(target, val.data + i * val.stride);
  }
}

const tinygltf::Accessor &checked_accessor(const tinygltf::Model &model, int index, const std::string &where) {
  if (index < 0 || size_t(index) >= model.accessors.size())
    throw Error(where, "accessor " + std::to_string(index) + " does not exist");
  return model.accessors[size_t(index)];
}

// The decoded array is counted before it is allocated: an accessor without a bufferView (zeros,
// perhaps with sparse values) is sized from its count alone.
void charge_elements(MemoryBudget &budget, const tinygltf::Accessor &acc, uint64_t element_bytes,
                     const std::string &where) {
  const uint64_t count = acc.count;
  const uint64_t bytes = count > UINT64_MAX / element_bytes ? UINT64_MAX : count * element_bytes;
  budget.charge(bytes, where, std::to_string(count) + " elements");
}

std::string accessor_where(const std::string &where, int index) {
  return where + " (accessors[" + std::to_string(index) + "])";
}

} // namespace

std::vector<glm::vec4> read_float_accessor(const tinygltf::Model &model, int index,
                                           std::initializer_list<int> expected_components, const std::string &where_in,
                                           MemoryBudget &budget) {
  const auto &acc = checked_accessor(model, index, where_in);
  const std::string where = accessor_where(where_in, index);
  const int csize = component_size(acc.componentType);
  const int ncomp = component_count(acc.type);
  if (csize == 0) throw Error(where, "componentType " + std::to_string(acc.componentType) + " is not valid");
  if (std::find(expected_components.begin(), expected_components.end(), ncomp) == expected_components.end())
    throw Error(where, "type has " + std::to_string(ncomp) + " components, which this attribute does not allow");
  const uint64_t element_size = uint64_t(csize) * uint64_t(ncomp);

  ElementSpan span;
  if (acc.bufferView >= 0)
    span = checked_span(model, acc.bufferView, acc.byteOffset, acc.count, element_size, true, where);
  charge_elements(budget, acc, sizeof(glm::vec4), where);
  std::vector<glm::vec4> out(acc.count, glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  auto decode_into = [&](glm::vec4 &dst, const unsigned char *src) {
    for (int c = 0; c < ncomp; ++c)
      dst[c] = decode_component(src + size_t(c) * size_t(csize), acc.componentType, acc.normalized);
  };
  if (span.data)
    for (size_t i = 0; i < acc.count; ++i)
      decode_into(out[i], span.data + i * span.stride);

  apply_sparse(model, acc, element_size, where,
               [&](uint32_t target, const unsigned char *src) { decode_into(out[target], src); });
  return out;
}

std::vector<uint32_t> read_index_accessor(const tinygltf::Model &model, int index, const std::string &where_in,
                                          MemoryBudget &budget) {
  const auto &acc = checked_accessor(model, index, where_in);
  const std::string where = accessor_where(where_in, index);
  if (acc.type != TINYGLTF_TYPE_SCALAR) throw Error(where, "indices must be SCALAR");
  if (acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    throw Error(where, "indices componentType " + std::to_string(acc.componentType) + " is not an unsigned integer");
  const int csize = component_size(acc.componentType);
  charge_elements(budget, acc, sizeof(uint32_t), where);
  std::vector<uint32_t> out(acc.count, 0u);
  if (acc.bufferView >= 0) {
    const ElementSpan span =
        checked_span(model, acc.bufferView, acc.byteOffset, acc.count, uint64_t(csize), false, where);
    for (size_t i = 0; i < acc.count; ++i)
      out[i] = decode_index(span.data + i * size_t(csize), acc.componentType);
  }
  apply_sparse(model, acc, uint64_t(csize), where,
               [&](uint32_t target, const unsigned char *src) { out[target] = decode_index(src, acc.componentType); });
  return out;
}

} // namespace dsr
