//! Writing flex tensors in place, for yana's own backend operations (`celu`, the learner's
//! fused Adam).

use burn::backend::flex::FlexTensor;
use burn::tensor::DType;

/// `t` as a contiguous f32 tensor that owns exactly its elements, so that
/// `storage_mut::<f32>()` is its elements and writes them without a copy: `t` itself when it
/// already is one (the usual case: an operation's fresh output), else a copy. `t` must be f32.
pub fn dense_owned_f32(t: FlexTensor) -> FlexTensor {
    let n = t.layout().num_elements();
    if t.is_unique() && t.layout().contiguous_offsets() == Some((0, n)) && t.bytes().len() == n * 4 {
        return t;
    }
    let c = t.to_contiguous();
    let mut out = FlexTensor::empty(c.layout().shape().clone(), DType::F32);
    if let Some(src) = c.as_slice::<f32>() {
        out.storage_mut::<f32>().copy_from_slice(src);
    }
    out
}
