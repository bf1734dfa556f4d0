//! The node plumbing every binary shares: the DDS context on `ROS_DOMAIN_ID`, the node in its
//! namespace with its remaps, typed publishers, subscriptions, servers and clients for the `msgs`
//! types, the six parameter services, `/rosout`, and the clock (`/clock` under `use_sim_time`).

use std::sync::Arc;
use std::time::Duration;

use futures::StreamExt;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Server,
    ServiceMapping, ServiceTypeName, Subscription,
};
use serde::{Deserialize, Serialize};

use crate::args::{resolve_name, RosArgs};
use crate::params::{CrossCheck, ParamSpec, Params};
use crate::qos;
use crate::NodeError;

/// A `msgs` type as ros2-client wants service payloads (its `Message` trait).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);
impl<T: Serialize + serde::de::DeserializeOwned> ros2_client::Message for Wire<T> {}

pub type TriggerServer =
    Server<Wire<msgs::std_srvs::TriggerRequest>, Wire<msgs::std_srvs::TriggerResponse>>;
pub type TriggerClient = ros2_client::Client<
    Wire<msgs::std_srvs::TriggerRequest>,
    Wire<msgs::std_srvs::TriggerResponse>,
>;
pub type SetBoolClient = ros2_client::Client<
    Wire<msgs::std_srvs::SetBoolRequest>,
    Wire<msgs::std_srvs::SetBoolResponse>,
>;
pub type SetBoolServer =
    Server<Wire<msgs::std_srvs::SetBoolRequest>, Wire<msgs::std_srvs::SetBoolResponse>>;

/// The default namespace of the suite (DESIGN.md section 4).
pub const DEFAULT_NAMESPACE: &str = "/gripper";

/// A node being set up: create every endpoint, then [`NodeBuilder::start`].
pub struct NodeBuilder {
    pub node: Node,
    pub args: RosArgs,
    pub namespace: String,
    pub name: String,
    pub params: Arc<Params>,
    param_servers: ParamServers,
    clock_sub: Option<Subscription<msgs::rosgraph_msgs::Clock>>,
    context: Context,
}

struct ParamServers {
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomic: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

/// `ROS_DOMAIN_ID` (0 when unset), checked: rmw accepts 0..=232.
pub fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| NodeError::Args(format!("ROS_DOMAIN_ID='{s}': valid range 0..=232"))),
    }
}

fn split_type(full: &str) -> (&str, &str) {
    // "pkg/msg/Type" or "pkg/srv/Type"
    let mut it = full.split('/');
    let pkg = it.next().unwrap_or_default();
    let _ = it.next();
    (pkg, it.next().unwrap_or_default())
}

impl NodeBuilder {
    /// Parses the process's command line, declares `specs` (validated against files and `-p`),
    /// and creates the node on `ROS_DOMAIN_ID`.
    pub fn new(
        default_name: &str,
        specs: Vec<ParamSpec>,
        cross_check: Option<CrossCheck>,
    ) -> Result<NodeBuilder, NodeError> {
        let args = RosArgs::parse(std::env::args().skip(1))?;
        Self::with_args(default_name, specs, cross_check, args)
    }

    pub fn with_args(
        default_name: &str,
        specs: Vec<ParamSpec>,
        cross_check: Option<CrossCheck>,
        args: RosArgs,
    ) -> Result<NodeBuilder, NodeError> {
        // DDS diagnostics (rustdds logs through `log`) go to stderr: errors only unless
        // RUST_LOG asks for more, e.g. RUST_LOG=rustdds=info. Without RUST_LOG, rustdds's
        // `pubsub` module is silenced: at a clean shutdown the participant stops before
        // ros2-client's own writers are dropped, and each of those reports "Cannot remove
        // Writer ... Disconnected" at error level (nobody is left to tell; nothing is wrong).
        let _ = env_logger::Builder::from_env(
            env_logger::Env::default().default_filter_or("error,rustdds::dds::pubsub=off"),
        )
        .try_init();
        if std::env::var_os("ROS_DISTRO").is_none() {
            // ros2-client warns without it; the suite speaks Jazzy.
            std::env::set_var("ROS_DISTRO", "jazzy");
        }
        let namespace = args
            .namespace
            .clone()
            .unwrap_or_else(|| DEFAULT_NAMESPACE.to_string());
        let name = args
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let fqn = if namespace == "/" {
            format!("/{name}")
        } else {
            format!("{namespace}/{name}")
        };
        let params = Arc::new(Params::declare(
            specs,
            cross_check,
            &fqn,
            &args.params_files,
            &args.parameters,
        )?);
        let context =
            Context::with_options(ros2_client::ContextOptions::new().domain_id(domain_id()?))
                .map_err(|e| NodeError::Ros(format!("DDS context: {e:?}")))?;
        let node_name = NodeName::new(&namespace, &name)
            .map_err(|e| NodeError::Args(format!("node name '{name}' in '{namespace}': {e:?}")))?;
        let mut node = context
            .clone()
            .new_node(
                node_name,
                NodeOptions::new()
                    .enable_rosout(true)
                    .start_parameter_services(false),
            )
            .map_err(|e| NodeError::Ros(format!("node: {e:?}")))?;
        let svc_qos = qos::services();
        let private = |n: &str| format!("{fqn}/{n}");
        macro_rules! pserver {
            ($n:expr, $t:expr) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::parse(&private($n)).map_err(|e| NodeError::Ros(format!("{e:?}")))?,
                    &ServiceTypeName::new("rcl_interfaces", $t),
                    svc_qos.clone(),
                    svc_qos.clone(),
                )
                .map_err(|e| NodeError::Ros(format!("{}: {e:?}", $n)))?
            };
        }
        let param_servers = ParamServers {
            get: pserver!("get_parameters", "GetParameters"),
            types: pserver!("get_parameter_types", "GetParameterTypes"),
            set: pserver!("set_parameters", "SetParameters"),
            set_atomic: pserver!("set_parameters_atomically", "SetParametersAtomically"),
            list: pserver!("list_parameters", "ListParameters"),
            describe: pserver!("describe_parameters", "DescribeParameters"),
        };
        let mut b = NodeBuilder {
            node,
            args,
            namespace,
            name,
            params,
            param_servers,
            clock_sub: None,
            context,
        };
        if b.params.values().bool("use_sim_time") && default_name != "gripper_sim" {
            b.clock_sub =
                Some(b.subscription::<msgs::rosgraph_msgs::Clock>("/clock", qos::clock())?);
        }
        Ok(b)
    }

    /// The fully qualified name of topic or service `name`, after the remaps.
    pub fn resolve(&self, name: &str) -> String {
        let full = resolve_name(&self.namespace, &self.name, name);
        for (from, to) in &self.args.remaps {
            if resolve_name(&self.namespace, &self.name, from) == full {
                return resolve_name(&self.namespace, &self.name, to);
            }
        }
        full
    }

    fn name_of(&self, name: &str) -> Result<Name, NodeError> {
        let full = self.resolve(name);
        Name::parse(&full).map_err(|e| NodeError::Args(format!("name '{full}': {e:?}")))
    }

    fn topic<T: msgs::Message>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        let (pkg, ty) = split_type(T::TYPE_NAME);
        let n = self.name_of(name)?;
        self.node
            .create_topic(&n, MessageTypeName::new(pkg, ty), qos)
            .map_err(|e| NodeError::Ros(format!("topic {name}: {e:?}")))
    }

    pub fn publisher<T: msgs::Message>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<T>, NodeError> {
        let topic = self.topic::<T>(name, &qos)?;
        self.node
            .create_publisher(&topic, Some(qos))
            .map_err(|e| NodeError::Ros(format!("publisher {name}: {e:?}")))
    }

    pub fn subscription<T: msgs::Message + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<T>, NodeError> {
        let topic = self.topic::<T>(name, &qos)?;
        self.node
            .create_subscription(&topic, Some(qos))
            .map_err(|e| NodeError::Ros(format!("subscription {name}: {e:?}")))
    }

    pub fn server<S: msgs::Service>(
        &mut self,
        name: &str,
    ) -> Result<Server<Wire<S::Request>, Wire<S::Response>>, NodeError>
    where
        S::Request: 'static,
        S::Response: 'static,
    {
        let (pkg, ty) = split_type(S::TYPE_NAME);
        let n = self.name_of(name)?;
        self.node
            .create_server(
                ServiceMapping::Enhanced,
                &n,
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| NodeError::Ros(format!("service {name}: {e:?}")))
    }

    pub fn client<S: msgs::Service>(
        &mut self,
        name: &str,
    ) -> Result<ros2_client::Client<Wire<S::Request>, Wire<S::Response>>, NodeError>
    where
        S::Request: 'static,
        S::Response: 'static,
    {
        let (pkg, ty) = split_type(S::TYPE_NAME);
        let n = self.name_of(name)?;
        self.node
            .create_client(
                ServiceMapping::Enhanced,
                &n,
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| NodeError::Ros(format!("client {name}: {e:?}")))
    }

    /// Starts the parameter services, the `ros_discovery_info` announcer and the clock; returns
    /// the running node.
    pub fn start(self) -> Result<Arc<RosNode>, NodeError> {
        // No ros2-client Spinner: it subscribes `/clock` as builtin_interfaces/msg/Time, which
        // would put a second, wrong type on `/clock` in every graph listing (ros2 topic list -t
        // shows both). The suite has its own clock (rosgraph_msgs/msg/Clock), serves the
        // parameter services itself, and needs none of the spinner's graph bookkeeping.
        let use_sim_time = self.params.values().bool("use_sim_time");
        let (clock_tx, _) = tokio::sync::watch::channel(msgs::builtin_interfaces::Time::default());
        let fqn = if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        };
        let node = Arc::new(RosNode {
            logging: self.node.logging_handle(),
            node: self.node,
            name: self.name,
            namespace: self.namespace,
            fqn,
            params: self.params.clone(),
            use_sim_time,
            clock: clock_tx,
        });
        serve_parameters(self.param_servers, self.params);
        announce(self.context)?;
        if let Some(sub) = self.clock_sub {
            let n = node.clone();
            tokio::spawn(async move {
                let stream = sub.async_stream();
                futures::pin_mut!(stream);
                while let Some(msg) = stream.next().await {
                    if let Ok((clock, _)) = msg {
                        n.clock.send_replace(clock.clock);
                    }
                }
            });
        }
        Ok(node)
    }
}

/// A running node: its clock, its parameters and its log.
pub struct RosNode {
    pub node: Node,
    pub name: String,
    pub namespace: String,
    /// `/namespace/name`.
    pub fqn: String,
    pub params: Arc<Params>,
    pub use_sim_time: bool,
    /// Latest `/clock` time (under `use_sim_time`).
    pub clock: tokio::sync::watch::Sender<msgs::builtin_interfaces::Time>,
    logging: ros2_client::NodeLoggingHandle,
}

/// Log levels of `rcl_interfaces/msg/Log`.
pub use ros2_client::log::LogLevel;

impl RosNode {
    /// Now, s: the latest `/clock` under `use_sim_time`, else the wall clock.
    pub fn now(&self) -> f64 {
        self.stamp().seconds()
    }

    /// Now as a stamp: the `/clock` time exactly as received under `use_sim_time`.
    pub fn stamp(&self) -> msgs::builtin_interfaces::Time {
        if self.use_sim_time {
            self.clock.borrow().clone()
        } else {
            msgs::builtin_interfaces::Time::from_seconds(wall_seconds())
        }
    }

    /// Logs to `/rosout` and stderr.
    pub fn log(&self, level: LogLevel, msg: &str) {
        crate::eprint_line!("[{:?}] [{}]: {msg}", level, self.fqn);
        ros2_client::rosout!(self.logging, level, "{}", msg);
    }

    /// Waits until the clock has reached `t` (s); on the wall clock, sleeps.
    pub async fn sleep_until(&self, t: f64) {
        if self.use_sim_time {
            let mut rx = self.clock.subscribe();
            let _ = rx.wait_for(|now| now.seconds() >= t - 1e-9).await;
        } else {
            let dt = t - wall_seconds();
            if dt > 0.0 {
                tokio::time::sleep(Duration::from_secs_f64(dt)).await;
            }
        }
    }
}

/// Seconds since the Unix epoch.
pub fn wall_seconds() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Answers every request of `server` with `handler`, each request in its own task (a long
/// handler, like a grip cycle, does not hold up the next call, which can then be refused).
pub fn serve<Req, Resp, F, Fut>(server: Server<Wire<Req>, Wire<Resp>>, handler: F)
where
    Req: Serialize + serde::de::DeserializeOwned + Clone + Send + Sync + 'static,
    Resp: Serialize + serde::de::DeserializeOwned + Send + Sync + 'static,
    F: Fn(Req) -> Fut + Send + Sync + 'static,
    Fut: std::future::Future<Output = Resp> + Send + 'static,
{
    let server = Arc::new(server);
    let handler = Arc::new(handler);
    tokio::spawn(async move {
        loop {
            match server.async_receive_request().await {
                Ok((id, Wire(req))) => {
                    let server = server.clone();
                    let handler = handler.clone();
                    tokio::spawn(async move {
                        let resp = handler(req).await;
                        if let Err(e) = server.async_send_response(id, Wire(resp)).await {
                            crate::eprint_line!("service response: {e:?}");
                        }
                    });
                }
                Err(e) => {
                    crate::eprint_line!("service request: {e:?}");
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            }
        }
    });
}

/// A `std_srvs/srv/Trigger` response.
pub fn trigger_response(
    success: bool,
    message: impl Into<String>,
) -> msgs::std_srvs::TriggerResponse {
    msgs::std_srvs::TriggerResponse {
        success,
        message: message.into(),
    }
}

/// Calls a Trigger service and waits at most `timeout` (wall) for the answer.
pub async fn call_trigger(
    client: &TriggerClient,
    timeout: Duration,
) -> Result<msgs::std_srvs::TriggerResponse, String> {
    call(client, msgs::std_srvs::TriggerRequest::default(), timeout).await
}

/// Calls a service and waits at most `timeout` (wall) for the answer.
pub async fn call<Req, Resp>(
    client: &ros2_client::Client<Wire<Req>, Wire<Resp>>,
    request: Req,
    timeout: Duration,
) -> Result<Resp, String>
where
    Req: Serialize + serde::de::DeserializeOwned + 'static,
    Resp: Serialize + serde::de::DeserializeOwned + 'static,
{
    let req = Wire(request);
    let call = async {
        let id = client
            .async_send_request(req)
            .await
            .map_err(|e| format!("{e:?}"))?;
        client
            .async_receive_response(id)
            .await
            .map(|Wire(r)| r)
            .map_err(|e| format!("{e:?}"))
    };
    tokio::time::timeout(timeout, call)
        .await
        .map_err(|_| format!("no answer within {timeout:?}"))?
}

fn serve_parameters(s: ParamServers, params: Arc<Params>) {
    macro_rules! answer {
        ($server:expr, |$req:ident| $body:expr) => {{
            let server = $server;
            let params = params.clone();
            tokio::spawn(async move {
                loop {
                    match server.async_receive_request().await {
                        Ok((id, $req)) => {
                            let p = &params;
                            let resp = {
                                let _ = p;
                                $body(p)
                            };
                            if let Err(e) = server.async_send_response(id, resp).await {
                                crate::eprint_line!("parameter service response: {e:?}");
                            }
                        }
                        Err(e) => {
                            crate::eprint_line!("parameter service request: {e:?}");
                            tokio::time::sleep(Duration::from_millis(10)).await;
                        }
                    }
                }
            });
        }};
    }
    answer!(s.get, |req| |p: &Arc<Params>| rcl::GetParametersResponse {
        values: p.get_raw(&req.names)
    });
    answer!(s.types, |req| |p: &Arc<Params>| {
        rcl::GetParameterTypesResponse {
            values: p.types(&req.names),
        }
    });
    answer!(s.describe, |req| |p: &Arc<Params>| {
        rcl::DescribeParametersResponse {
            values: p.describe(&req.names),
        }
    });
    answer!(s.list, |req| |p: &Arc<Params>| {
        let (names, prefixes) = p.list(&req.prefixes, req.depth);
        rcl::ListParametersResponse {
            result: rcl::ListParametersResult { names, prefixes },
        }
    });
    answer!(s.set, |req| |p: &Arc<Params>| rcl::SetParametersResponse {
        results: req
            .parameter
            .iter()
            .map(|raw| {
                let v: ros2_client::ParameterValue = raw.value.clone().into();
                result(p.set_all(&[(raw.name.clone(), v)]))
            })
            .collect()
    });
    answer!(s.set_atomic, |req| |p: &Arc<Params>| {
        let all: Vec<(String, ros2_client::ParameterValue)> = req
            .parameter
            .iter()
            .map(|raw| (raw.name.clone(), raw.value.clone().into()))
            .collect();
        rcl::SetParametersAtomicallyResponse {
            result: result(p.set_all(&all)),
        }
    });
}

fn result(r: Result<(), String>) -> ros2_client::parameters::raw::SetParametersResult {
    match r {
        Ok(()) => ros2_client::parameters::raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => ros2_client::parameters::raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// The ticks a node publishes its state on: every `/clock` message under `use_sim_time`, else
/// every `wall_period` of the wall clock.
pub struct Ticker {
    clock: Option<tokio::sync::watch::Receiver<msgs::builtin_interfaces::Time>>,
    interval: tokio::time::Interval,
}

impl Ticker {
    pub fn new(node: &RosNode, wall_period: Duration) -> Ticker {
        let mut interval = tokio::time::interval(wall_period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        Ticker {
            clock: node.use_sim_time.then(|| node.clock.subscribe()),
            interval,
        }
    }

    /// Waits for the next tick and returns its time stamp.
    pub async fn tick(&mut self) -> msgs::builtin_interfaces::Time {
        match &mut self.clock {
            Some(rx) => {
                if rx.changed().await.is_err() {
                    std::future::pending::<()>().await;
                }
                rx.borrow_and_update().clone()
            }
            None => {
                self.interval.tick().await;
                msgs::builtin_interfaces::Time::from_seconds(wall_seconds())
            }
        }
    }
}

/// `std_msgs/Header` stamped `stamp` in `frame_id`.
pub fn header(stamp: &msgs::builtin_interfaces::Time, frame_id: &str) -> msgs::std_msgs::Header {
    msgs::std_msgs::Header {
        stamp: stamp.clone(),
        frame_id: frame_id.to_string(),
    }
}

/// Calls `f` for every message `sub` receives (in a task of its own).
pub fn on_message<T, F>(sub: Subscription<T>, mut f: F)
where
    T: serde::de::DeserializeOwned + Send + Sync + 'static,
    F: FnMut(T) + Send + 'static,
{
    tokio::spawn(async move {
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        while let Some(msg) = stream.next().await {
            match msg {
                Ok((m, _info)) => f(m),
                Err(e) => crate::eprint_line!("receive: {e:?}"),
            }
        }
    });
}

/// A one-status `diagnostic_msgs/DiagnosticArray` (`level`: 0 OK, 1 WARN, 2 ERROR).
pub fn diagnostic(
    stamp: &msgs::builtin_interfaces::Time,
    name: &str,
    level: u8,
    message: &str,
    values: &[(&str, String)],
) -> msgs::diagnostic_msgs::DiagnosticArray {
    msgs::diagnostic_msgs::DiagnosticArray {
        header: header(stamp, ""),
        status: vec![msgs::diagnostic_msgs::DiagnosticStatus {
            level,
            name: name.to_string(),
            message: message.to_string(),
            hardware_id: name.to_string(),
            values: values
                .iter()
                .map(|(k, v)| msgs::diagnostic_msgs::KeyValue {
                    key: k.to_string(),
                    value: v.clone(),
                })
                .collect(),
        }],
    }
}

/// Republishes this participant's `ros_discovery_info` (its nodes and their endpoints) now and
/// then. ros2-client publishes it once per endpoint change on a transient-local writer, and a
/// late-joining rclpy was seen to miss it (the node absent from `ros2 node list` while its topics
/// work): every 0.5 s for the first 10 s, then every 5 s, the latest sample is sent again.
fn announce(context: Context) -> Result<(), NodeError> {
    use ros2_client::builtin_topics::ros_discovery;
    let dp = context.domain_participant();
    let topic = dp
        .create_topic(
            ros_discovery::TOPIC_NAME.to_string(),
            ros_discovery::TYPE_NAME.to_string(),
            &ros_discovery::QOS_PUB,
            ros2_client::dds::rustdds::TopicKind::NoKey,
        )
        .map_err(|e| NodeError::Ros(format!("ros_discovery_info topic: {e:?}")))?;
    let publisher = dp
        .create_publisher(&ros_discovery::QOS_PUB)
        .map_err(|e| NodeError::Ros(format!("ros_discovery_info publisher: {e:?}")))?;
    let writer = publisher
        .create_datawriter_no_key_cdr::<ros2_client::entities_info::ParticipantEntitiesInfo>(
            &topic, None,
        )
        .map_err(|e| NodeError::Ros(format!("ros_discovery_info writer: {e:?}")))?;
    tokio::spawn(async move {
        let started = std::time::Instant::now();
        loop {
            if let Err(e) = writer.write(context.participant_entities_info(), None) {
                crate::eprint_line!("ros_discovery_info: {e:?}");
            }
            let period = if started.elapsed() < Duration::from_secs(10) {
                500
            } else {
                5000
            };
            tokio::time::sleep(Duration::from_millis(period)).await;
        }
    });
    Ok(())
}
