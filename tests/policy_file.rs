//! Policy files round-trip bit for bit through safetensors, and a corrupt, truncated or
//! mismatched file is rejected with an error that names the file and the problem.
use ccdrl::policy::actor_net::ActorCritic;
use ccdrl::policy::file::{PolicyFile, PolicyMeta};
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
