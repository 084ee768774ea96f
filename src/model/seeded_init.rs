//! Seeded initialisation of a fresh network's variables.
//!
//! candle draws a new variable's initial values from its CPU random
//! generator, which cannot be seeded (`Device::set_seed` fails on the CPU),
//! so two trainings or fine-tunes of a fresh network with the same seed
//! started from different weights and ended with different fills. This
//! backend draws them instead from a generator seeded by the caller, with
//! the distributions candle's [`Init`] names (`candle_nn::init`, after
//! PyTorch's `torch.nn.init`), and keeps them in an ordinary [`VarMap`], so
//! saving, loading and the optimiser work as before. The model's `load`
//! creates its variables in a fixed order, so the same seed gives the same
//! weights.

use candle_core::{DType, Device, Result, Shape, Tensor, Var};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap, init::NormalOrUniform};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard};

/// A builder backend over a [`VarMap`]: variables it lacks are created there,
/// drawn from a seeded generator.
pub struct SeededInit {
    vars: VarMap,
    rng: Mutex<StdRng>,
}

impl SeededInit {
    fn new(vars: &VarMap, seed: u64) -> SeededInit {
        SeededInit { vars: vars.clone(), rng: Mutex::new(StdRng::seed_from_u64(seed)) }
    }

    /// A builder for a model's `load` whose new variables land in `vars`.
    pub fn builder(vars: &VarMap, seed: u64, dev: &Device) -> VarBuilder<'static> {
        VarBuilder::from_backend(Box::new(SeededInit::new(vars, seed)), DType::F32, dev.clone())
    }

    /// The variables, locked for a lookup of `name`.
    fn vars(&self, name: &str) -> Result<MutexGuard<'_, HashMap<String, Var>>> {
        self.vars.data().lock().map_err(|_| poisoned(name))
    }
}

fn poisoned(name: &str) -> candle_core::Error {
    candle_core::Error::Msg(format!("initialisation of {name}: a lock was poisoned"))
}

/// The values `init` gives a variable of `shape` (`name`, for errors), drawn
/// from `rng` in f32 (the model's type) from the distributions
/// `candle_nn::Init::var` draws from, with its fan and gain for Kaiming.
fn draw(init: Init, shape: &Shape, name: &str, rng: &mut StdRng) -> Result<Vec<f32>> {
    let n = shape.elem_count();
    let uniform = |rng: &mut StdRng, lo: f64, up: f64| -> Result<Vec<f32>> {
        if up > lo {
            Ok((0..n).map(|_| rng.random_range(lo..up) as f32).collect())
        } else if up == lo {
            Ok(vec![lo as f32; n])
        } else {
            candle_core::bail!("initialisation of {name}: uniform from {lo} to {up} is not a range")
        }
    };
    let normal = |rng: &mut StdRng, mean: f64, stdev: f64| -> Result<Vec<f32>> {
        let d = Normal::new(mean, stdev)
            .map_err(|e| candle_core::Error::Msg(format!("initialisation of {name}: normal({mean}, {stdev}): {e}")))?;
        Ok((0..n).map(|_| d.sample(rng) as f32).collect())
    };
    Ok(match init {
        Init::Const(v) => vec![v as f32; n],
        Init::Uniform { lo, up } => uniform(rng, lo, up)?,
        Init::Randn { mean, stdev } => normal(rng, mean, stdev)?,
        Init::Kaiming { dist, fan, non_linearity } => {
            let std = non_linearity.gain() / (fan.for_shape(shape) as f64).sqrt();
            match dist {
                NormalOrUniform::Uniform => {
                    let bound = 3f64.sqrt() * std;
                    uniform(rng, -bound, bound)?
                }
                NormalOrUniform::Normal => normal(rng, 0.0, std)?,
            }
        }
    })
}

impl SimpleBackend for SeededInit {
    fn get(&self, s: Shape, name: &str, h: Init, dtype: DType, dev: &Device) -> Result<Tensor> {
        let mut vars = self.vars(name)?;
        if let Some(v) = vars.get(name) {
            if v.shape() != &s {
                candle_core::bail!("shape mismatch on {name}: {s:?} <> {:?}", v.shape())
            }
            return Ok(v.as_tensor().clone());
        }
        let mut rng = self.rng.lock().map_err(|_| poisoned(name))?;
        let values = draw(h, &s, name, &mut rng)?;
        let var = Var::from_tensor(&Tensor::from_vec(values, s, dev)?.to_dtype(dtype)?)?;
        let t = var.as_tensor().clone();
        vars.insert(name.to_string(), var);
        Ok(t)
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> Result<Tensor> {
        match self.vars(name)?.get(name) {
            Some(v) => Ok(v.as_tensor().clone()),
            None => candle_core::bail!("no variable {name} to get without its shape"),
        }
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.vars.data().lock().map(|v| v.contains_key(name)).unwrap_or(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_nn::init::{FanInOut, NonLinearity};

    #[test]
    fn the_draws_follow_the_distribution_candle_names() {
        let mut rng = StdRng::seed_from_u64(3);
        let shape = Shape::from((64, 100));
        let k =
            Init::Kaiming { dist: NormalOrUniform::Uniform, fan: FanInOut::FanIn, non_linearity: NonLinearity::ReLU };
        let w = draw(k, &shape, "w", &mut rng).unwrap();
        // fan-in 100, ReLU gain sqrt(2): uniform on ±sqrt(3)·sqrt(2)/10
        let bound = (6f64).sqrt() / 10.0;
        assert!(w.iter().all(|v| (v.abs() as f64) < bound));
        let max = w.iter().fold(0f32, |m, v| m.max(v.abs())) as f64;
        assert!(max > 0.95 * bound, "{max} fills the range up to {bound}");
        let moments = |v: &[f32]| {
            let mean = v.iter().map(|x| *x as f64).sum::<f64>() / v.len() as f64;
            (mean, (v.iter().map(|x| (*x as f64 - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
        };
        let (mean, sd) = moments(&draw(Init::Randn { mean: 1.0, stdev: 0.5 }, &shape, "n", &mut rng).unwrap());
        assert!((mean - 1.0).abs() < 0.03 && (sd - 0.5).abs() < 0.03, "mean {mean}, sd {sd}");
        // candle_nn::linear's weights: Kaiming normal, fan-in (100 here) or fan-out (64)
        for (fan, n) in [(FanInOut::FanIn, 100.0), (FanInOut::FanOut, 64.0)] {
            let k = Init::Kaiming { dist: NormalOrUniform::Normal, fan, non_linearity: NonLinearity::ReLU };
            let (mean, sd) = moments(&draw(k, &shape, "k", &mut rng).unwrap());
            let want = 2f64.sqrt() / f64::sqrt(n);
            assert!(mean.abs() < 0.01 && (sd / want - 1.0).abs() < 0.05, "{fan:?}: mean {mean}, sd {sd}, want {want}");
        }
        assert!(draw(Init::Const(0.25), &shape, "c", &mut rng).unwrap().iter().all(|v| *v == 0.25));
        let e = draw(Init::Uniform { lo: 1.0, up: 0.0 }, &shape, "bad", &mut rng).unwrap_err();
        assert!(e.to_string().contains("bad"), "{e}");
    }

    #[test]
    fn the_same_seed_builds_the_same_variables_and_another_seed_others() {
        let dev = Device::Cpu;
        let build = |seed| {
            let vars = VarMap::new();
            let vb = SeededInit::builder(&vars, seed, &dev);
            let a = candle_nn::linear(8, 4, vb.pp("a")).unwrap();
            let b = candle_nn::linear(4, 2, vb.pp("b")).unwrap();
            // a variable asked for again is the one made before
            let again = vb.pp("a").get((4, 8), "weight").unwrap();
            assert_eq!(again.to_vec2::<f32>().unwrap(), a.weight().to_vec2::<f32>().unwrap());
            assert!(vb.pp("a").get((3, 8), "weight").is_err(), "a shape mismatch is an error");
            assert_eq!(vars.all_vars().len(), 4);
            [a.weight(), b.weight()].map(|w| w.flatten_all().unwrap().to_vec1::<f32>().unwrap())
        };
        assert_eq!(build(1), build(1));
        assert_ne!(build(1), build(2));
    }
}
