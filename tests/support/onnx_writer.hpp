// Test support: a tiny ONNX writer (hand-encoded protobuf wire format) so tests can build models whose
// outputs are known and run the DNN adapters' whole decode path through a real cv::dnn::Net.
// Only what the tests need: ModelProto{ir_version, opset_import, graph}, GraphProto{node, name,
// initializer, input, output}, NodeProto{input, output, name, op_type}, TensorProto{dims, data_type,
// float_data | int64_data, name}, ValueInfoProto{name, type.tensor_type{elem_type, shape}}.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace racetick::test::onnx {

/// Protobuf wire-format builder for one message.
class Message {
 public:
  void varint_field(int field, std::uint64_t v) {
    key(field, 0);
    varint(v);
  }
  void bytes_field(int field, const std::string& s) {
    key(field, 2);
    varint(s.size());
    buf_ += s;
  }
  void message_field(int field, const Message& m) { bytes_field(field, m.buf_); }
  void packed_floats(int field, const std::vector<float>& v) {
    std::string s(v.size() * 4, '\0');
    for (std::size_t i = 0; i < v.size(); ++i) std::memcpy(&s[4 * i], &v[i], 4);  // little endian
    bytes_field(field, s);
  }
  void packed_varints(int field, const std::vector<std::int64_t>& v) {
    Message m;
    for (std::int64_t x : v) m.varint(static_cast<std::uint64_t>(x));
    bytes_field(field, m.buf_);
  }
  [[nodiscard]] const std::string& bytes() const { return buf_; }

 private:
  void key(int field, int wire) {
    varint((static_cast<std::uint64_t>(field) << 3) | static_cast<std::uint64_t>(wire));
  }
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      buf_.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    buf_.push_back(static_cast<char>(v));
  }
  std::string buf_;
};

inline constexpr int float_type = 1;
inline constexpr int int64_type = 7;

inline Message float_tensor(const std::string& name, const std::vector<std::int64_t>& dims,
                            const std::vector<float>& values) {
  Message t;
  t.packed_varints(1, dims);
  t.varint_field(2, float_type);
  t.packed_floats(4, values);
  t.bytes_field(8, name);
  return t;
}

inline Message int64_tensor(const std::string& name, const std::vector<std::int64_t>& dims,
                            const std::vector<std::int64_t>& values) {
  Message t;
  t.packed_varints(1, dims);
  t.varint_field(2, int64_type);
  t.packed_varints(7, values);
  t.bytes_field(8, name);
  return t;
}

inline Message value_info(const std::string& name, const std::vector<std::int64_t>& shape) {
  Message s;
  for (std::int64_t d : shape) {
    Message dim;
    dim.varint_field(1, static_cast<std::uint64_t>(d));
    s.message_field(1, dim);
  }
  Message tensor;
  tensor.varint_field(1, float_type);
  tensor.message_field(2, s);
  Message type;
  type.message_field(1, tensor);
  Message vi;
  vi.bytes_field(1, name);
  vi.message_field(2, type);
  return vi;
}

/// AttributeProto{name, ints, type = INTS}.
inline Message ints_attribute(const std::string& name, const std::vector<std::int64_t>& values) {
  Message a;
  a.bytes_field(1, name);
  for (std::int64_t v : values) a.varint_field(8, static_cast<std::uint64_t>(v));
  a.varint_field(20, 7);
  return a;
}

inline Message node(const std::string& op, const std::vector<std::string>& inputs,
                    const std::vector<std::string>& outputs, const std::string& name,
                    const std::vector<Message>& attributes = {}) {
  Message n;
  for (const auto& i : inputs) n.bytes_field(1, i);
  for (const auto& o : outputs) n.bytes_field(2, o);
  n.bytes_field(3, name);
  n.bytes_field(4, op);
  for (const auto& a : attributes) n.message_field(5, a);
  return n;
}

/// A model with input "images" [1, 3, h, w] whose output "output0" is the constant tensor `values`
/// of shape `out_shape` whatever the image: GlobalAveragePool -> 1x1 Conv with zero weights and
/// the values as bias -> Reshape. All three ops are in OpenCV 4.6's ONNX importer.
inline std::string constant_output_model(int h, int w, const std::vector<std::int64_t>& out_shape,
                                         const std::vector<float>& values) {
  const auto channels = static_cast<std::int64_t>(values.size());
  Message graph;
  graph.message_field(1, node("GlobalAveragePool", {"images"}, {"pooled"}, "pool"));
  graph.message_field(1, node("Conv", {"pooled", "conv_w", "conv_b"}, {"conv"}, "conv",
                              {ints_attribute("kernel_shape", {1, 1})}));
  graph.message_field(1, node("Reshape", {"conv", "out_shape"}, {"output0"}, "reshape"));
  graph.bytes_field(2, "racetick_test_model");
  graph.message_field(5, float_tensor("conv_w", {channels, 3, 1, 1},
                                      std::vector<float>(static_cast<std::size_t>(channels) * 3, 0.0f)));
  graph.message_field(5, float_tensor("conv_b", {channels}, values));
  graph.message_field(5, int64_tensor("out_shape", {static_cast<std::int64_t>(out_shape.size())}, out_shape));
  graph.message_field(11, value_info("images", {1, 3, h, w}));
  graph.message_field(12, value_info("output0", out_shape));
  Message opset;
  opset.bytes_field(1, "");
  opset.varint_field(2, 12);
  Message model;
  model.varint_field(1, 7);  // ir_version
  model.bytes_field(2, "racetick-tests");
  model.message_field(7, graph);
  model.message_field(8, opset);
  return model.bytes();
}

inline void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace racetick::test::onnx
