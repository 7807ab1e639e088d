//! Averages the weights of several exported actors of one variant (as stochastic weight
//! averaging does with checkpoints of one run): `average_actors OUT_DIR DIR...`, each DIR
//! holding an `actor.bpk` (from `launcher export-model`). Writes `OUT_DIR/actor.bpk` and a
//! `model.toml` naming its sources, so `launcher eval --model OUT_DIR` evaluates the average.
use anyhow::{Context, Result, bail};
use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor};
use std::path::PathBuf;
use yana_shared::model::{Actor, NetConfig};

/// Collects every float parameter, in traversal order.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
        self.0.push(p.val().flatten(0, D - 1));
    }
}

/// Replaces every float parameter by the next collected sum, divided by `n`.
struct Mean {
    sums: std::vec::IntoIter<Tensor<1>>,
    n: f64,
}

impl ModuleMapper for Mean {
    fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let sum = self.sums.next().expect("the actors have the same parameters");
        let n = self.n;
        p.map(|t| sum.reshape(t.shape()) / n)
    }
}

fn main() -> Result<()> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [out, dirs @ ..] = args.as_slice() else { bail!("usage: average_actors OUT_DIR DIR...") };
    if dirs.is_empty() {
        bail!("usage: average_actors OUT_DIR DIR...");
    }
    let device = Device::flex();
    let net = NetConfig::new(true);
    let mut sums: Option<Vec<Tensor<1>>> = None;
    let mut first: Option<Actor> = None;
    for d in dirs {
        let path = d.join("actor.bpk");
        let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let actor = yana_shared::flat_weights::load_any(net.init_actor(&device), &bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let mut c = Collect(Vec::new());
        actor.visit(&mut c);
        sums = Some(match sums {
            None => c.0,
            Some(s) => s.into_iter().zip(c.0).map(|(a, b)| a + b).collect(),
        });
        first.get_or_insert(actor);
    }
    let (Some(sums), Some(first)) = (sums, first) else { bail!("no actors") };
    let avg: Actor = first.map(&mut Mean { sums: sums.into_iter(), n: dirs.len() as f64 });
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let bytes = avg.to_bytes().map_err(|e| anyhow::anyhow!("serialise: {e}"))?;
    std::fs::write(out.join("actor.bpk"), bytes)?;
    let sources = dirs.iter().map(|d| d.display().to_string()).collect();
    let info = yana_shared::model_info::ModelInfo { edge_embedder: true, sources: Some(sources), ..Default::default() };
    info.save(&out.join("model.toml"), "the mean of the weights of these actors")?;
    eprintln!("average_actors: the mean of {} actors in {}", dirs.len(), out.display());
    Ok(())
}
