//! Policy files round-trip bit for bit through safetensors, and a corrupt, truncated or
//! mismatched file is rejected with an error that names the file and the problem.
use ccdrl::policy::actor_net::ActorCritic;
use ccdrl::policy::file::{PolicyFile, PolicyMeta};
use ccdrl_sitl::observation::ObsVariant;
use rand::SeedableRng;
use std::path::PathBuf;

fn sample() -> PolicyFile {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut ac = ActorCritic::<f32>::orthogonal(&mut rng, 2f64.sqrt(), 0.01, 1.0);
    ac.obs_rms.mean[3] = 0.25;
    ac.obs_rms.var[7] = 2.5;
    ac.obs_rms.count = 12345.0;
    PolicyFile {
        meta: PolicyMeta {
            mode: 9,
            arms: [0.25, 0.15, 0.15, 0.15],
            n_max: 1000.0,
            obs_clip: 10.0,
            steps_trained: 123_456,
            eval_reward: 181.5,
            source_revision: "test-rev".into(),
            seed: 7,
            warm_start_from: Some(1),
            hyperparameters: "{}".into(),
            variant: ObsVariant::Paper12,
        },
        ac,
        opt: None,
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccdrl-policy-file-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn a_saved_policy_loads_back_bit_for_bit() {
    let f = sample();
    let p = tmp("roundtrip.safetensors");
    f.save(&p).unwrap();
    let g = PolicyFile::load(&p).unwrap();
    assert_eq!(g.meta, f.meta);
    for (a, b) in [(&f.ac.actor, &g.ac.actor), (&f.ac.critic, &g.ac.critic)] {
        assert!(a.params.iter().zip(&b.params).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    assert!(f.ac.obs_rms.mean.iter().zip(&g.ac.obs_rms.mean).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(f.ac.obs_rms.var.iter().zip(&g.ac.obs_rms.var).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(g.ac.obs_rms.count, 12345.0);
}

#[test]
fn a_truncated_file_is_rejected_naming_the_file() {
    let p = tmp("truncated.safetensors");
    sample().save(&p).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let e = PolicyFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("truncated.safetensors"), "{e}");
}

#[test]
fn garbage_is_rejected_as_not_a_safetensors_file() {
    let p = tmp("garbage.safetensors");
    std::fs::write(&p, b"this is not a policy").unwrap();
    let e = PolicyFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("garbage.safetensors") && e.contains("not a safetensors file"), "{e}");
}

#[test]
fn a_missing_file_is_an_io_error_naming_the_file() {
    let e = PolicyFile::load(&tmp("absent.safetensors")).unwrap_err().to_string();
    assert!(e.contains("absent.safetensors"), "{e}");
}

#[test]
fn a_tensor_of_the_wrong_shape_is_rejected_naming_the_tensor() {
    // A foreign safetensors file: right metadata, but a 32-wide first layer.
    let f = sample();
    let p = tmp("shape.safetensors");
    f.save(&p).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let wrong = vec![0u8; 32 * 12 * 4];
    let mut tensors: Vec<(String, safetensors::tensor::TensorView<'_>)> =
        st.tensors().into_iter().filter(|(n, _)| n != "actor.l1.weight").collect();
    tensors.push((
        "actor.l1.weight".into(),
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![32, 12], &wrong).unwrap(),
    ));
    let out = safetensors::serialize(tensors, header.metadata()).unwrap();
    std::fs::write(&p, out).unwrap();
    let e = PolicyFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("shape.safetensors") && e.contains("actor.l1.weight"), "{e}");
}

#[test]
fn a_file_of_another_format_is_rejected_naming_the_format_key() {
    let p = tmp("format.safetensors");
    let data = vec![0u8; 4];
    let t = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![1], &data).unwrap();
    let md = std::collections::HashMap::from([("format".to_string(), "pt".to_string())]);
    std::fs::write(&p, safetensors::serialize([("x", t)], &Some(md)).unwrap()).unwrap();
    let e = PolicyFile::load(&p).unwrap_err().to_string();
    assert!(e.contains("format.safetensors") && e.contains("format"), "{e}");
}

/// A policy of the 20-input variant (issue 9).
fn rotors20() -> PolicyFile {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    let ac = ActorCritic::<f32>::orthogonal_in(&mut rng, 20, 2f64.sqrt(), 1.0, 1.0);
    let mut f = sample();
    f.ac = ac;
    f.meta.variant = ObsVariant::Rotors20;
    f
}

#[test]
fn the_observation_variant_is_written_and_read_and_sizes_the_first_layer() {
    let f = rotors20();
    let p = tmp("rotors20.safetensors");
    f.save(&p).unwrap();
    let g = PolicyFile::load(&p).unwrap();
    assert_eq!(g.meta.variant, ObsVariant::Rotors20);
    assert!(f.ac.actor.params.iter().zip(&g.ac.actor.params).all(|(x, y)| x.to_bits() == y.to_bits()));
    let bytes = std::fs::read(&p).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(st.tensor("actor.l1.weight").unwrap().shape(), &[64, 20]);
    assert_eq!(st.tensor("obs_norm.mean").unwrap().shape(), &[20]);
    let (_, h) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    assert_eq!(h.metadata().as_ref().unwrap()["obs_variant"], "rotors20");
    // A paper12 policy stays [64, 12] on disk (files of the paper's shape).
    let p12 = tmp("paper12.safetensors");
    sample().save(&p12).unwrap();
    let bytes = std::fs::read(&p12).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    assert_eq!(st.tensor("actor.l1.weight").unwrap().shape(), &[64, 12]);
}

#[test]
fn a_policy_acts_on_its_variants_inputs_and_only_on_them() {
    use ccdrl::policy::single::Policy;
    use ccdrl_sitl::controller::{Controller, Measurement};
    let r = ccdrl_sitl::trajectory::Reference::figure8().sample(0.0);
    let m0 = Measurement {
        t: 0.0,
        state: ccdrl_sitl::State::at_rest(r.p),
        arms: [0.2; 4],
        rotors: [400.0; 4],
        ages: Default::default(),
    };
    let m1 = Measurement { rotors: [700.0; 4], ..m0 };
    let mut robust = Policy::from_file(&rotors20());
    let (a0, a1) = (robust.update(&m0, &r), {
        robust.reset();
        robust.update(&m1, &r)
    });
    assert!(a0.iter().zip(&a1).any(|(x, y)| (x - y).abs() > 1e-6), "rotors20 must see the rotor speeds");
    let mut paper = Policy::from_file(&sample());
    let (b0, b1) = (paper.update(&m0, &r), paper.update(&m1, &r));
    assert_eq!(b0, b1, "paper12 must not see them");
}

#[test]
fn a_blend_of_mixed_variants_is_refused_naming_the_file() {
    let p = ccdrl_sitl::VehicleParams::paper();
    let d = std::env::temp_dir().join(format!("ccdrl-mixed-variants-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    for k in 1..=16 {
        let src = ccdrl::policy::blend::mode_file(std::path::Path::new("config/policies/paper12"), k);
        let mut f = PolicyFile::load(&src).unwrap();
        if k == 7 {
            let r = rotors20();
            f.ac = r.ac;
            f.meta.variant = ObsVariant::Rotors20;
        }
        f.save(&ccdrl::policy::blend::mode_file(&d, k)).unwrap();
    }
    let e = ccdrl::policy::blend::CcDrl::load(&d, &p, ccdrl::weights::BlendMethod::Maxnorm).unwrap_err().to_string();
    assert!(e.contains("mode07.safetensors") && e.contains("rotors20") && e.contains("paper12"), "{e}");
}
