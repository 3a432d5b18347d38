//! `hari play`: the command that builds the agent a person assists and serves the page.

use std::path::PathBuf;

use super::PlayArgs;
use super::agents::{load, make_agent, parse_exec};
use crate::agents::learned::Decoding;
use crate::config::Preset;
use crate::experiment::Variant;
use crate::han::assistant::HanAssistant;
use crate::han::tasks::Split;
use crate::play::episode::AgentPair;
use crate::play::{MakeAgent, Play, PlaySetup, serve};

pub fn play(a: PlayArgs) -> anyhow::Result<()> {
    let preset = a.world.preset()?;
    let decoding = a.agent.decoding();
    if decoding.is_none() {
        make_agent(a.agent, &preset)?;
    } else if !a.exec.is_learned() {
        anyhow::bail!(
            "--agent {}: ψθ reads the trained π̂'s outputs, so it needs --exec learned",
            a.agent
        );
    }
    let variant = Variant::of(&preset);
    let loaded = load(
        &a.world,
        &a.run,
        &preset,
        a.exec,
        decoding.is_some().then_some(&variant),
    )?;
    let source = loaded.source.name();
    let log = a.log.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/play/{}-{source}/exchanges.jsonl",
            preset.name
        ))
    });
    let trace = a
        .trace
        .clone()
        .unwrap_or_else(|| log.with_file_name("trace.jsonl"));
    let served: Vec<Split> = Split::VAL.iter().chain(&Split::TEST).copied().collect();
    let signature = format!(
        "preset {} · world {source} · agent {} · exec {}",
        preset.name, a.agent, a.exec
    );
    let make_agent = agent_factory(&a, &preset, decoding, loaded.learned)?;
    let setup = PlaySetup {
        world: loaded.world,
        datasets: loaded
            .datasets
            .into_iter()
            .filter(|d| served.contains(&d.header.split))
            .collect(),
        env: preset.env.clone(),
        assistant: HanAssistant::new(preset.l_max)?,
        seed: preset.seed,
        l_max: preset.l_max,
        agent_name: a.agent.to_string(),
        signature,
        log,
        trace,
        make_agent,
    };
    let play = Play::new(setup)?;
    let resumed = play.running();
    serve(play, a.port, |url| {
        println!(
            "hari play: serving {url} ({resumed} unfinished episodes resumed from the log; open \
             this address, token included: the API answers only requests that carry it)"
        );
        use std::io::Write;
        let _ = std::io::stdout().flush();
    })
}

/// π̂ and ψθ afresh for every assisted episode: the trained ones, or the named privileged
/// executor and rule agent.
fn agent_factory(
    a: &PlayArgs,
    preset: &Preset,
    decoding: Option<Decoding>,
    learned: Option<super::agents::Learned>,
) -> anyhow::Result<MakeAgent> {
    let (name, rules, exec_choice) = (a.agent, preset.clone(), a.exec);
    Ok(match learned {
        Some(l) => Box::new(move || {
            let exec = l.exec(&rules, false);
            let policy = match decoding.and_then(|d| l.policy(&exec, d)) {
                Some(p) => Box::new(p) as Box<dyn crate::framework::IntentionPolicy>,
                None => make_agent(name, &rules)?,
            };
            Ok(AgentPair {
                exec: Box::new(exec),
                policy,
            })
        }),
        None => Box::new(move || {
            Ok(AgentPair {
                exec: parse_exec(exec_choice)?,
                policy: make_agent(name, &rules)?,
            })
        }),
    })
}
