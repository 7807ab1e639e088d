//! Writing flex tensors in place, for yana's own backend operations (`celu`, the learner's
//! fused Adam).

use burn::backend::flex::FlexTensor;
use burn::tensor::{Shape, TensorData};

/// `t` as a contiguous f32 tensor that owns exactly its elements, so that
/// `storage_mut::<f32>()` is its elements and writes them without a copy: `t` itself when it
/// already is one (the usual case: an operation's fresh output), else a copy. `t` must be f32.
pub fn dense_owned_f32(t: FlexTensor) -> FlexTensor {
    let n = t.layout().num_elements();
    if t.is_unique() && t.layout().contiguous_offsets() == Some((0, n)) && t.bytes().len() == n * 4 {
        return t;
    }
    let c = t.to_contiguous();
    let shape = c.layout().shape().clone();
    match c.as_slice::<f32>() {
        Some(src) => f32_tensor(src.to_vec(), shape),
        None => f32_tensor(vec![0.0; n], shape),
    }
}

/// A contiguous f32 tensor that takes `values` as its storage, without a copy.
/// (`FlexTensor::empty` zeroes a byte buffer and then copies it once more into an aligned one,
/// which was a memset and a memcpy of every new tensor in `perf`.)
pub fn f32_tensor(values: Vec<f32>, shape: Shape) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}
